#version 450 core
// The frame's outline (Fig. 7 of the seed paper): points on the rays of the frame's border pixels.
layout(location = 0) in vec3 a_position_in_mount;

uniform mat4 u_clip_from_mount;

out vec3 v_position_in_mount;

void main() {
  v_position_in_mount = a_position_in_mount;
  gl_Position = u_clip_from_mount * vec4(a_position_in_mount, 1.0);
}
