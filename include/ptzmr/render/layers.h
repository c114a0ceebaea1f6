// What a render draws: the panorama sphere, the live frame projected onto it, the frame's outline,
// the glTF content (`--layers panorama,frame,outline,content`).
#pragma once

#include <string>

namespace ptzmr::render {

struct Layers {
  bool panorama = true;
  bool frame = true;
  bool outline = true;
  bool content = true;

  // A comma list of panorama, frame, outline, content (at least one). Throws Error on anything else.
  static Layers Parse(const std::string& list);
  std::string ToString() const;
};

} // namespace ptzmr::render
