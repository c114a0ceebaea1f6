#include "ptzmr/render/window_context.h"

#include "gl_api.h"
#include "ptzmr/util/error.h"

#include <GLFW/glfw3.h>
#include <cstdlib>
#include <mutex>

namespace ptzmr::render {

namespace {

std::mutex& GlfwMutex() {
  static std::mutex mutex;
  return mutex;
}
int& GlfwUsers() {
  static int users = 0;
  return users;
}
std::string& LastGlfwError() {
  static std::string error;
  return error;
}

void OnGlfwError(int /*code*/, const char* description) {
  LastGlfwError() = description;
}

const char kHeadlessHint[] = "render headless instead (`ptzmr render --out ...` uses OSMesa, no display)";

// glfwInit once per process while windows exist; glfwTerminate after the last one.
void AcquireGlfw() {
  std::lock_guard<std::mutex> lock(GlfwMutex());
  if (GlfwUsers() == 0) {
    glfwSetErrorCallback(&OnGlfwError);
    const char* display = std::getenv("DISPLAY");
    if (display == nullptr || display[0] == '\0') {
      throw Error(std::string("cannot open a window: no X display (DISPLAY is not set); ") + kHeadlessHint);
    }
    if (glfwInit() != GLFW_TRUE) {
      throw Error("cannot open a window on display " + std::string(display) + " (" + LastGlfwError() + "); " +
                  kHeadlessHint);
    }
  }
  ++GlfwUsers();
}

void ReleaseGlfw() {
  std::lock_guard<std::mutex> lock(GlfwMutex());
  if (--GlfwUsers() == 0)
    glfwTerminate();
}

} // namespace

void WindowOptions::Check() const {
  Require(width > 0 && height > 0 && width <= 16384 && height <= 16384,
          "window size must be between 1 and 16384 pixels");
}

std::unique_ptr<WindowContext> WindowContext::Open(const WindowOptions& options) {
  options.Check();
  AcquireGlfw();
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_VISIBLE, options.visible ? GLFW_TRUE : GLFW_FALSE);
  GLFWwindow* window =
      glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    const std::string reason = LastGlfwError();
    ReleaseGlfw();
    throw Error("cannot create an OpenGL 4.5 core window (" + reason + "); " + kHeadlessHint);
  }
  std::unique_ptr<WindowContext> context(new WindowContext(window));
  context->MakeCurrent();
  glfwSwapInterval(options.vsync ? 1 : 0);
  context->gl_->Load(&glfwGetProcAddress);
  return context;
}

WindowContext::WindowContext(GLFWwindow* window) : window_(window) {}

WindowContext::~WindowContext() {
  glfwDestroyWindow(window_);
  ReleaseGlfw();
}

void WindowContext::MakeCurrent() {
  glfwMakeContextCurrent(window_);
}
bool WindowContext::ShouldClose() const {
  return glfwWindowShouldClose(window_) == GLFW_TRUE;
}
void WindowContext::RequestClose() {
  glfwSetWindowShouldClose(window_, GLFW_TRUE);
}
void WindowContext::SwapBuffers() {
  glfwSwapBuffers(window_);
}
void WindowContext::PollEvents() {
  glfwPollEvents();
}
void WindowContext::FramebufferSize(int* width, int* height) const {
  glfwGetFramebufferSize(window_, width, height);
}

} // namespace ptzmr::render
