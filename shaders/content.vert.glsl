#version 450 core
// glTF content: positions and normals in the content frame (glTF axes turned to the mount's), placed
// in the mount frame by u_mount_from_content.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;

uniform mat4 u_clip_from_mount;
uniform mat4 u_mount_from_content;
uniform mat3 u_normal_mount_from_content;

out vec3 v_position_in_mount;
out vec3 v_normal_in_mount;
out vec2 v_uv;

void main() {
  vec4 p = u_mount_from_content * vec4(a_position, 1.0);
  v_position_in_mount = p.xyz;
  v_normal_in_mount = u_normal_mount_from_content * a_normal;
  v_uv = a_uv;
  gl_Position = u_clip_from_mount * p;
}
