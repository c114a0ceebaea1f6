// Progress of long work on standard error: a bar on a terminal, a line every few seconds otherwise.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace ptzmr {

class Progress {
 public:
  // `total` steps of `label`; quiet = no output at all (for tests and library use).
  Progress(std::string label, std::size_t total, bool quiet = false);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Marks `steps` more steps done; redraws at most ~10 times a second.
  void Advance(std::size_t steps = 1);
  // Ends the line with a summary (elapsed time); called by the destructor if not before.
  void Finish();

  // Global switch used by the command line's --quiet.
  static void SetQuiet(bool quiet);

 private:
  void Draw(bool force);

  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool quiet_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace ptzmr
