#include "ptzmr/render/context.h"

#include "gl_api.h"
#include "ptzmr/util/error.h"

#include <GL/osmesa.h>
#include <vector>

namespace ptzmr::render {

GlContext::GlContext() : gl_(std::make_unique<internal::GlApi>()) {}
GlContext::~GlContext() = default;

std::string GlContext::RendererName() const {
  return gl_->String(GL_RENDERER);
}
std::string GlContext::VersionString() const {
  return gl_->String(GL_VERSION);
}
int GlContext::MaxTextureSize() const {
  return gl_->Integer(GL_MAX_TEXTURE_SIZE);
}

namespace {

// OSMesa needs a colour buffer to make a context current; the renderer draws into its own
// framebuffer objects, so a tiny one suffices.
constexpr int kDummySize = 4;

class OsMesaContext final : public GlContext {
public:
  OsMesaContext() : buffer_(kDummySize * kDummySize * 4) {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           24,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           4,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           5,
                           0};
    context_ = OSMesaCreateContextAttribs(attribs, nullptr);
    Require(context_ != nullptr, "OSMesa cannot create an OpenGL 4.5 core context");
    MakeCurrent();
    gl_->Load(&OSMesaGetProcAddress);
  }
  ~OsMesaContext() override { OSMesaDestroyContext(context_); }

  void MakeCurrent() override {
    Require(OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, kDummySize, kDummySize) != 0,
            "OSMesa cannot make its context current");
  }
  std::string BackendName() const override { return "osmesa"; }

private:
  std::vector<unsigned char> buffer_;
  OSMesaContext context_ = nullptr;
};

} // namespace

std::unique_ptr<GlContext> CreateOffscreenContext() {
  return std::make_unique<OsMesaContext>();
}

} // namespace ptzmr::render
