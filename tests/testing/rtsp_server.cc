#include "testing/rtsp_server.h"

#include <arpa/inet.h>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <netinet/in.h>
#include <poll.h>
#include <sstream>
#include <sys/socket.h>
#include <thread>
#include <unistd.h>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace ptzmr::testing {

namespace {

// argv: port (0: any free one), mount, lifetime in ms, launch description. Prints the bound port.
constexpr const char* kServerScript = R"(
import sys, gi
gi.require_version('Gst', '1.0'); gi.require_version('GstRtspServer', '1.0')
from gi.repository import Gst, GstRtspServer, GstRtsp, GLib
Gst.init(None)
server = GstRtspServer.RTSPServer()
server.set_address('127.0.0.1')
server.set_service(sys.argv[1])
factory = GstRtspServer.RTSPMediaFactory()
factory.set_launch('( ' + sys.argv[4] + ' )')
factory.set_shared(True)
factory.set_protocols(GstRtsp.RTSPLowerTrans.TCP)
server.get_mount_points().add_factory(sys.argv[2], factory)
server.attach(None)
print(server.get_bound_port(), flush=True)
loop = GLib.MainLoop()
GLib.timeout_add(int(sys.argv[3]), loop.quit)   # never outlives the test
loop.run()
)";

using Clock = std::chrono::steady_clock;

std::string Tail(const fs::path& p, std::size_t max_chars = 600) {
  std::ifstream in(p);
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  return s.size() <= max_chars ? s : "..." + s.substr(s.size() - max_chars);
}

// True when an RTSP OPTIONS request to 127.0.0.1:port gets "RTSP/1.0 200" back before `end`: the
// server's main loop runs (a listening socket alone would accept the connection before that).
bool AnswersOptions(int port, const std::string& url, Clock::time_point end) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return false;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string reply;
  if (connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0) {
    const std::string request = "OPTIONS " + url + " RTSP/1.0\r\nCSeq: 1\r\n\r\n";
    if (send(fd, request.data(), request.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(request.size())) {
      while (Clock::now() < end && reply.find("\r\n") == std::string::npos) {
        pollfd p{fd, POLLIN, 0};
        if (poll(&p, 1, 50) <= 0)
          continue;
        char buffer[256];
        const ssize_t n = recv(fd, buffer, sizeof buffer, 0);
        if (n <= 0)
          break;
        reply.append(buffer, static_cast<std::size_t>(n));
      }
    }
  }
  close(fd);
  return reply.rfind("RTSP/1.0 200", 0) == 0;
}

} // namespace

std::string RtspServerOptions::Check() const {
  if (launch.find("name=pay0") == std::string::npos)
    return "the launch pipeline has no payloader named pay0";
  if (mount.empty() || mount[0] != '/')
    return "the mount point must begin with '/'";
  if (!(lifetime_s > 0.0) || !(start_timeout_s > 0.0))
    return "lifetime_s and start_timeout_s must be positive";
  return {};
}

RtspServer::RtspServer(RtspServerOptions options) : options_(std::move(options)) {
  script_ = dir_ / "rtsp_server.py";
  std::ofstream(script_) << kServerScript;
}

RtspServer::~RtspServer() {
  Kill();
}

std::string RtspServer::url() const {
  return "rtsp://127.0.0.1:" + std::to_string(port_) + options_.mount;
}

bool RtspServer::Fail(const std::string& why) {
  Kill();
  const std::string stderr_text = Tail(dir_ / "stderr.txt");
  error_ = "RTSP server: " + why + (stderr_text.empty() ? "" : "; its stderr: " + stderr_text);
  return false;
}

bool RtspServer::Start(const fs::path& media, int port) {
  Kill();
  error_.clear();
  if (const std::string problem = options_.Check(); !problem.empty())
    return Fail(problem);
  std::string launch = options_.launch;
  for (std::size_t at = launch.find("{media}"); at != std::string::npos; at = launch.find("{media}", at))
    launch.replace(at, 7, media.string());
  const Clock::time_point end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                   std::chrono::duration<double>(options_.start_timeout_s));
  process_ = std::make_unique<ChildProcess>(
      std::vector<std::string>{"/usr/bin/python3", script_.string(), std::to_string(port), options_.mount,
                               std::to_string(std::lround(1000.0 * options_.lifetime_s)), launch},
      fs::path{}, dir_ / "stderr.txt");
  const std::string line = process_->FirstLine(std::chrono::duration<double>(end - Clock::now()).count());
  const int bound = line.empty() ? 0 : std::atoi(line.c_str());
  if (line == "-1") // attach() failed
    return Fail("could not listen on 127.0.0.1:" + std::to_string(port) + " (in use?)");
  if (bound <= 0)
    return Fail("did not start (python3-gi, gir1.2-gst-rtsp-server-1.0), printed '" + line + "'");
  if (port != 0 && bound != port)
    return Fail("bound port " + std::to_string(bound) + " instead of " + std::to_string(port));
  const std::string bound_url = "rtsp://127.0.0.1:" + std::to_string(bound) + options_.mount;
  while (!AnswersOptions(bound, bound_url, end)) {
    if (Clock::now() >= end)
      return Fail("no answer at " + bound_url + " within " +
                  std::to_string(std::lround(options_.start_timeout_s)) + " s");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  port_ = bound;
  return true;
}

void RtspServer::Kill() {
  if (process_)
    process_->Kill();
  process_.reset();
}

} // namespace ptzmr::testing
