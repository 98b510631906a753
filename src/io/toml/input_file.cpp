// Bounded input reading and UTF-8 validation (include/r2r/io/input_file.hpp).
#include "r2r/io/input_file.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "r2r/error.hpp"

namespace r2r::io {

namespace {

/// Closes a descriptor on every exit path.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

int input_wait_ms() {
  const char* env = std::getenv("R2R_INPUT_WAIT_S");
  if (env == nullptr || *env == '\0') return kInputWaitMs;
  char* end = nullptr;
  const double s = std::strtod(env, &end);
  if (*end != '\0' || !std::isfinite(s) || s < 0.001 || s > 3600)
    throw ConfigError("R2R_INPUT_WAIT_S = " + check::quote(env, 40) + ": must be a number of seconds in [0.001, 3600]");
  return static_cast<int>(std::lround(s * 1000));
}

std::string read_input_file(const std::string& path, std::size_t max_bytes, std::string_view what, int wait_ms,
                            bool regular_only) {
  const std::string name = check::printable(path);
  const std::string kind(what);
  if (path.empty()) throw ConfigError(kind + ": the path is empty");
  // O_NONBLOCK: opening a FIFO without a writer returns at once instead of blocking in open().
  Fd f;
  f.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (f.fd < 0) throw ConfigError(name + ": cannot open " + kind + " (" + std::strerror(errno) + ")");
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) throw ConfigError(name + ": cannot open " + kind + " (" + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) throw ConfigError(name + ": is a directory, not a " + kind);
  const bool regular = S_ISREG(st.st_mode);
  if (!regular && regular_only)
    throw ConfigError(name + ": is not a regular file (a device, FIFO or socket); a " + kind + " must be one");
  if (regular) {  // blocking reads: a regular file never waits
    const int fl = ::fcntl(f.fd, F_GETFL);
    if (fl >= 0) ::fcntl(f.fd, F_SETFL, fl & ~O_NONBLOCK);
  }
  const int wait = wait_ms < 0 ? input_wait_ms() : wait_ms;
  std::string text;
  char buf[1 << 16];
  for (;;) {
    if (!regular) {
      // A FIFO, pipe or device: wait at most `wait` ms for each piece (a FIFO without a writer shows
      // no event at all; one whose writer left reports POLLHUP, and read() then returns 0).
      pollfd p{f.fd, POLLIN, 0};
      const auto start = std::chrono::steady_clock::now();
      int left = wait, got = 0;
      for (;;) {
        got = ::poll(&p, 1, left);
        if (got >= 0 || errno != EINTR) break;
        const auto spent = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start);
        left = std::max(0, wait - static_cast<int>(spent.count()));
      }
      if (got < 0) throw ConfigError(name + ": cannot read " + kind + " (" + std::strerror(errno) + ")");
      if (got == 0)
        throw ConfigError(name + ": no data for " + check::fmt(wait / 1000.0) + " s from this " + kind +
                          " (a FIFO without a writer?); inputs that are not regular files are read with that wait "
                          "(R2R_INPUT_WAIT_S)");
    }
    const ssize_t got = ::read(f.fd, buf, sizeof buf);
    if (got < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      throw ConfigError(name + ": cannot read " + kind + " (" + std::strerror(errno) + ")");
    }
    if (got == 0) break;
    if (text.size() + static_cast<std::size_t>(got) > max_bytes)
      throw ConfigError(name + ": " + kind + " is larger than the limit of " + std::to_string(max_bytes) + " bytes");
    text.append(buf, static_cast<std::size_t>(got));
  }
  return text;
}
std::optional<Utf8Error> find_invalid_utf8(std::string_view s) {
  Utf8Error pos;
  std::size_t i = 0;
  const std::size_t n = s.size();
  auto cont = [&](std::size_t k) { return k < n && (static_cast<unsigned char>(s[k]) & 0xC0) == 0x80; };
  while (i < n) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t len = 0;
    if (c < 0x80) {
      len = 1;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = cont(i + 1) ? 2 : 0;
    } else if (c >= 0xE0 && c <= 0xEF) {
      const auto c1 = i + 1 < n ? static_cast<unsigned char>(s[i + 1]) : 0;
      const bool ok1 = (c == 0xE0) ? (c1 >= 0xA0 && c1 <= 0xBF) : (c == 0xED) ? (c1 >= 0x80 && c1 <= 0x9F)
                                                                                  : cont(i + 1);
      len = ok1 && cont(i + 2) ? 3 : 0;
    } else if (c >= 0xF0 && c <= 0xF4) {
      const auto c1 = i + 1 < n ? static_cast<unsigned char>(s[i + 1]) : 0;
      const bool ok1 = (c == 0xF0) ? (c1 >= 0x90 && c1 <= 0xBF) : (c == 0xF4) ? (c1 >= 0x80 && c1 <= 0x8F)
                                                                                  : cont(i + 1);
      len = ok1 && cont(i + 2) && cont(i + 3) ? 4 : 0;
    }
    if (len == 0) return pos;
    if (c == '\n') {
      ++pos.line;
      pos.column = 1;
    } else {
      ++pos.column;
    }
    i += len;
  }
  return std::nullopt;
}

}  // namespace r2r::io
