#include "ptzmr/render/layers.h"

#include "ptzmr/util/error.h"

#include <sstream>

namespace ptzmr::render {

Layers Layers::Parse(const std::string& list) {
  Layers layers{false, false, false, false};
  std::stringstream stream(list);
  std::string item;
  bool any = false;
  while (std::getline(stream, item, ',')) {
    if (item == "panorama") {
      layers.panorama = true;
    } else if (item == "frame") {
      layers.frame = true;
    } else if (item == "outline") {
      layers.outline = true;
    } else if (item == "content") {
      layers.content = true;
    } else {
      throw Error("unknown layer '" + item + "' in '" + list +
                  "' (choose from panorama,frame,outline,content)");
    }
    any = true;
  }
  Require(any, "--layers needs at least one of panorama,frame,outline,content");
  return layers;
}

std::string Layers::ToString() const {
  std::string out;
  const auto add = [&out](bool on, const char* name) {
    if (!on)
      return;
    if (!out.empty())
      out += ",";
    out += name;
  };
  add(panorama, "panorama");
  add(frame, "frame");
  add(outline, "outline");
  add(content, "content");
  return out;
}

} // namespace ptzmr::render
