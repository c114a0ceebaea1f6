// The on-screen back end: a GLFW 3.3 window with an OpenGL 4.5 core context. It needs an X display
// (DISPLAY); without one Open() throws Error pointing to the headless mode (CreateOffscreenContext,
// `ptzmr render --out`).
#pragma once

#include "ptzmr/render/context.h"

#include <memory>
#include <string>

struct GLFWwindow;

namespace ptzmr::render {

struct WindowOptions {
  int width = 1280;
  int height = 720;
  std::string title = "ptzmr";
  bool visible = true; // false: a hidden window (tests under Xvfb)
  bool vsync = false;

  void Check() const; // throws Error
};

class WindowContext final : public GlContext {
public:
  static std::unique_ptr<WindowContext> Open(const WindowOptions& options);
  ~WindowContext() override;

  void MakeCurrent() override;
  std::string BackendName() const override { return "glfw"; }

  bool ShouldClose() const;
  void RequestClose();
  void SwapBuffers();
  static void PollEvents();
  // Size of the window's default framebuffer in pixels.
  void FramebufferSize(int* width, int* height) const;
  GLFWwindow* handle() const { return window_; }

private:
  explicit WindowContext(GLFWwindow* window);
  GLFWwindow* window_;
};

} // namespace ptzmr::render
