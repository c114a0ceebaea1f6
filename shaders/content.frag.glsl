#version 450 core
// glTF metallic-roughness materials reduced to what a mixed-reality overlay needs: base colour
// (factor × texture), alpha mask, KHR_materials_unlit, and a Lambert term from a light above.
in vec3 v_position_in_mount;
in vec3 v_normal_in_mount;
in vec2 v_uv;
out vec4 out_color;

uniform vec3 u_eye_in_mount;
uniform vec4 u_base_color;
uniform int u_has_texture;
uniform sampler2D u_texture;
uniform int u_unlit;
uniform float u_alpha_cutoff;  // < 0: opaque
uniform vec3 u_light_in_mount;  // unit direction towards the light

void main() {
  vec4 c = u_base_color;
  if (u_has_texture != 0) c *= texture(u_texture, v_uv);
  if (u_alpha_cutoff >= 0.0 && c.a < u_alpha_cutoff) discard;
  if (u_unlit == 0) {
    vec3 n = normalize(v_normal_in_mount);
    // Light the side that faces the eye (independent of winding).
    if (dot(n, u_eye_in_mount - v_position_in_mount) < 0.0) n = -n;
    c.rgb *= 0.35 + 0.65 * max(dot(n, u_light_in_mount), 0.0);
  }
  out_color = vec4(c.rgb, 1.0);
}
