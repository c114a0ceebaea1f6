// An RTSP server on 127.0.0.1 for tests of live streams: Debian's GStreamer RTSP server (gst-rtsp-server
// through python3-gi, packages python3-gi and gir1.2-gst-rtsp-server-1.0) serving one GStreamer launch
// pipeline, killed on demand (reconnection tests) and always by the destructor.
#pragma once

#include "testing/child_process.h"
#include "testing/testing.h"

#include <filesystem>
#include <memory>
#include <string>

namespace ptzmr::testing {

struct RtspServerOptions {
  // The gst-launch description of the served media, payloaded as `pay0` (e.g. "... ! rtph264pay
  // name=pay0 pt=96"); "{media}" in it is replaced by the media path given to Start().
  std::string launch;
  std::string mount = "/test"; // the stream is rtsp://127.0.0.1:PORT<mount>
  // The server quits by itself after lifetime_s, so that it never outlives a test that lost track of it.
  double lifetime_s = 60.0;
  // Start() gives up when the server has not answered an RTSP OPTIONS request by then.
  double start_timeout_s = 15.0;
  // Empty when usable, else what is wrong.
  std::string Check() const;
};

class RtspServer {
public:
  // Writes the server script into a fresh TempDir; nothing runs until Start().
  explicit RtspServer(RtspServerOptions options);
  ~RtspServer(); // kills the server
  RtspServer(const RtspServer&) = delete;
  RtspServer& operator=(const RtspServer&) = delete;

  // Serves the launch pipeline (with `media` in place of "{media}") on `port`, 0 for a free one, killing
  // a server this object runs first. True once the server answers; otherwise false, with error() saying
  // why (the server's stderr included) and the process killed.
  bool Start(const std::filesystem::path& media = {}, int port = 0);
  // SIGKILL at once (a stream cut midway).
  void Kill();
  // The port of the last successful Start() (kept after Kill(), for a restart on the same port), or 0.
  int port() const { return port_; }
  std::string url() const;
  const std::string& error() const { return error_; }

private:
  bool Fail(const std::string& why);

  RtspServerOptions options_;
  TempDir dir_;
  std::filesystem::path script_;
  std::unique_ptr<ChildProcess> process_;
  int port_ = 0;
  std::string error_;
};

} // namespace ptzmr::testing
