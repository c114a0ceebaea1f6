#version 450 core
// Widens each outline segment to a quad u_width_px wide in output pixels (core profile OpenGL does
// not promise wide lines), extended by half the width at both ends so that corners close. Each quad
// vertex carries its end's mount position, for the fragment shader's clipping to the visible sphere.
layout(lines) in;
layout(triangle_strip, max_vertices = 4) out;

in vec3 v_position_in_mount[];
out vec3 g_position_in_mount;

uniform vec2 u_viewport_px;
uniform float u_width_px;

void Emit(vec2 pixel, float depth, vec3 position_in_mount) {
  gl_Position = vec4(pixel / (0.5 * u_viewport_px), depth, 1.0);
  g_position_in_mount = position_in_mount;
  EmitVertex();
}

void main() {
  vec4 a = gl_in[0].gl_Position;
  vec4 b = gl_in[1].gl_Position;
  if (a.w <= 0.0 || b.w <= 0.0) return;  // behind the eye
  vec2 pa = a.xy / a.w * 0.5 * u_viewport_px;
  vec2 pb = b.xy / b.w * 0.5 * u_viewport_px;
  vec2 dir = pb - pa;
  float len = length(dir);
  dir = len > 1e-6 ? dir / len : vec2(1.0, 0.0);
  vec2 half_normal = 0.5 * u_width_px * vec2(-dir.y, dir.x);
  vec2 half_along = 0.5 * u_width_px * dir;
  float za = clamp(a.z / a.w, -1.0, 1.0);
  float zb = clamp(b.z / b.w, -1.0, 1.0);
  // The mount position runs along the segment, linearly in the image (segments are short: the error
  // against the perspective-correct position only moves a clipped end by a fraction of a pixel).
  vec3 ma = v_position_in_mount[0];
  vec3 mb = v_position_in_mount[1];
  vec3 along = len > 1e-6 ? (mb - ma) * (0.5 * u_width_px / len) : vec3(0.0);
  Emit(pa - half_along + half_normal, za, ma - along);
  Emit(pa - half_along - half_normal, za, ma - along);
  Emit(pb + half_along + half_normal, zb, mb + along);
  Emit(pb + half_along - half_normal, zb, mb + along);
  EndPrimitive();
}
