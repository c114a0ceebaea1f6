#version 450 core
// The outline is drawn where the frame itself can be (sphere.frag.glsl): on the part of the sphere that
// exists (below the horizon for the half-sphere) and that the eye sees from inside (the cut-away), so
// in the above and orbit views it follows the sphere instead of running past the rim.
in vec3 g_position_in_mount;
out vec4 out_color;

uniform vec4 u_color;
uniform vec3 u_eye_in_mount;
uniform float u_sphere_radius;
uniform float u_max_sin_tilt;  // sin of the sphere's top tilt: 0 for the half-sphere, 1 for the whole

void main() {
  vec3 d = normalize(g_position_in_mount);
  if (-d.y > u_max_sin_tilt) discard;  // above the half-sphere's rim (mount Y points down)
  vec3 on_sphere = u_sphere_radius * d;
  if (dot(on_sphere, u_eye_in_mount - on_sphere) > 0.0) discard;  // seen from outside: cut away
  out_color = u_color;
}
