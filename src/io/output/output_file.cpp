// Safe output files (rules in include/r2r/io/output_file.hpp and docs/csv.md).
#include "r2r/io/output_file.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "r2r/error.hpp"

namespace r2r::io {

namespace {

namespace fs = std::filesystem;

// ---- temporary files in flight, unlinked by the signal handler ---------------------------------
// Fixed slots so the handler touches no allocator or lock (unlink is async-signal-safe).
constexpr int kSlots = 64;
struct Slot {
  std::atomic<int> state{0};  // 0 free, 1 being filled, 2 active
  bool directory = false;     // a staging directory: removed with its contents (depth <= 3)
  char path[PATH_MAX]{};
};
Slot g_slots[kSlots];
std::atomic<int> g_in_flight{0};

/// Reserves a free slot (state 1: being filled, ignored by the handler); -1 when all are taken.
int claim_slot() {
  for (int k = 0; k < kSlots; ++k) {
    int expected = 0;
    if (g_slots[k].state.compare_exchange_strong(expected, 1)) return k;
  }
  return -1;
}
/// Hands a reserved slot to the handler: `path` (with its NUL, < PATH_MAX) is unlinked, or removed
/// as a tree when `directory`, on SIGINT/SIGTERM/SIGHUP.
void activate_slot(int k, const char* path, std::size_t size_with_nul, bool directory) {
  std::memcpy(g_slots[k].path, path, size_with_nul);
  g_slots[k].directory = directory;
  g_slots[k].state.store(2, std::memory_order_release);
}
/// Frees slot k (if any) and sets k to -1.
void free_slot(int& k) {
  if (k >= 0) g_slots[k].state.store(0, std::memory_order_release);
  k = -1;
}

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};
struct sigaction g_previous[3];

// Removes everything inside the open directory `dirfd`, subdirectories to `depth` levels, with
// raw system calls only (getdents64, unlinkat, openat, close: no allocation, async-signal-safe).
void clear_directory(int dirfd, int depth) {
  alignas(8) char buf[2048];
  for (int pass = 0; pass < 64; ++pass) {  // entries are removed while reading: re-read until empty
    bool removed = false;
    ::lseek(dirfd, 0, SEEK_SET);
    for (;;) {
      const long got = ::syscall(SYS_getdents64, dirfd, buf, sizeof buf);
      if (got <= 0) break;
      for (long off = 0; off < got;) {
        struct Entry { std::uint64_t ino; std::int64_t off; unsigned short reclen; unsigned char type; char name[1]; };
        const auto* e = reinterpret_cast<const Entry*>(buf + off);
        off += e->reclen;
        const char* name = e->name;
        if (name[0] == '.' && (name[1] == '\0' || (name[1] == '.' && name[2] == '\0'))) continue;
        if (e->type == DT_DIR) {
          if (depth <= 0) continue;
          const int sub = ::openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
          if (sub >= 0) {
            clear_directory(sub, depth - 1);
            ::close(sub);
          }
          removed |= ::unlinkat(dirfd, name, AT_REMOVEDIR) == 0;
        } else {
          removed |= ::unlinkat(dirfd, name, 0) == 0;
        }
      }
    }
    if (!removed) return;
  }
}

void remove_directory_tree(const char* path) {
  const int fd = ::open(path, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return;
  clear_directory(fd, 3);
  ::close(fd);
  ::rmdir(path);
}

void on_signal(int sig, siginfo_t* info, void* ctx) {
  for (Slot& s : g_slots) {
    if (s.state.load(std::memory_order_acquire) != 2) continue;
    if (s.directory)
      remove_directory_tree(s.path);
    else
      ::unlink(s.path);
  }
  for (int k = 0; k < 3; ++k) {
    if (kSignals[k] != sig) continue;
    const struct sigaction& prev = g_previous[k];
    if (prev.sa_flags & SA_SIGINFO) {
      if (prev.sa_sigaction) prev.sa_sigaction(sig, info, ctx);
      return;
    }
    if (prev.sa_handler == SIG_IGN) return;
    if (prev.sa_handler != SIG_DFL && prev.sa_handler != nullptr) {
      prev.sa_handler(sig);
      return;
    }
    // Default disposition: restore it and re-raise (delivered when this handler returns).
    ::sigaction(sig, &prev, nullptr);
    ::raise(sig);
  }
}

void install_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int k = 0; k < 3; ++k) {
      struct sigaction old {};
      if (::sigaction(kSignals[k], nullptr, &old) != 0) continue;
      if (!(old.sa_flags & SA_SIGINFO) && old.sa_handler == SIG_IGN) continue;  // keep "ignored"
      g_previous[k] = old;
      struct sigaction sa {};
      sa.sa_sigaction = on_signal;
      sa.sa_flags = SA_SIGINFO | SA_RESTART;
      sigemptyset(&sa.sa_mask);
      ::sigaction(kSignals[k], &sa, nullptr);
    }
  });
}

/// A temporary file beside the target: created exclusively, registered for the signal handler,
/// unlinked unless committed.
class TempFile {
 public:
  explicit TempFile(const std::string& target) {
    install_handlers();
    const fs::path t(target);
    const fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
    std::string tmpl = (dir / ("." + t.filename().string() + ".tmp-XXXXXX")).string();
    if (tmpl.size() >= PATH_MAX) throw ConfigError(check::quote(target) + ": path too long");
    slot_ = claim_slot();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    // No signal between creating the file and registering it for the handler.
    sigset_t block, old;
    sigemptyset(&block);
    for (const int sig : kSignals) sigaddset(&block, sig);
    ::pthread_sigmask(SIG_BLOCK, &block, &old);
    fd_ = ::mkstemp(buf.data());  // O_CREAT | O_EXCL, mode 0600
    if (fd_ >= 0 && slot_ >= 0) activate_slot(slot_, buf.data(), buf.size(), false);
    ::pthread_sigmask(SIG_SETMASK, &old, nullptr);
    if (fd_ < 0) {
      const int e = errno;
      release();
      throw ConfigError(check::quote(target) + ": cannot create a temporary file in " + check::quote(dir.string()) +
                        ": " + std::strerror(e));
    }
    path_ = buf.data();
    ++g_in_flight;
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!path_.empty() && !committed_) ::unlink(path_.c_str());
    if (!path_.empty()) --g_in_flight;
    release();
  }
  int fd() const { return fd_; }
  const std::string& path() const { return path_; }
  /// Closes the descriptor (reporting a failed close) and renames over target.
  void commit(const std::string& target) {
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) throw std::runtime_error(check::quote(target) + ": write failed: " + std::strerror(errno));
    if (::rename(path_.c_str(), target.c_str()) != 0)
      throw std::runtime_error(check::quote(target) + ": cannot move into place: " + std::strerror(errno));
    committed_ = true;
  }

 private:
  void release() { free_slot(slot_); }
  int fd_ = -1;
  int slot_ = -1;
  bool committed_ = false;
  std::string path_;
};

void write_all(int fd, std::string_view text, const std::string& path) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(check::quote(path) + ": write failed: " + std::strerror(errno));
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
}

mode_t new_file_mode() {
  static const mode_t mode = [] {
    const mode_t m = ::umask(022);
    ::umask(m);
    return static_cast<mode_t>(0666 & ~m);
  }();
  return mode;
}

enum class Kind { kNew, kRegular, kStream };

struct Target {
  std::string path;  ///< what to write: the symlink's final target, else the path itself
  Kind kind = Kind::kNew;
  struct stat st {};
};

/// Resolves and checks the output path (rules in the header).
Target resolve(const std::string& path, const std::vector<std::string>& inputs, std::string_view what) {
  const std::string name = std::string(what) + " " + check::quote(path);
  if (path.empty()) throw ConfigError(std::string(what) + ": the path is empty; give a file name");
  if (path.size() >= PATH_MAX) throw ConfigError(name + ": path too long");
  Target t;
  t.path = path;
  struct stat lst {};
  if (::lstat(path.c_str(), &lst) == 0 && S_ISLNK(lst.st_mode)) {
    char* real = ::realpath(path.c_str(), nullptr);
    if (real) {
      t.path = real;
      std::free(real);
    } else {
      // A /proc "magic" link (/dev/stdout -> /proc/self/fd/1 -> "pipe:[...]" or "socket:[...]") has no
      // path to resolve, but stat() through it reaches the open file: a pipe or a character device is
      // written through it in place (below); anything else stays refused.
      struct stat through {};
      if (::stat(path.c_str(), &through) != 0 || !(S_ISFIFO(through.st_mode) || S_ISCHR(through.st_mode)))
        throw ConfigError(name + ": is a symbolic link to a missing or unreachable file; refusing to follow it");
    }
  }
  if (::stat(t.path.c_str(), &t.st) == 0) {
    const mode_t m = t.st.st_mode;
    if (S_ISDIR(m)) throw ConfigError(name + ": is a directory; give a file name");
    if (S_ISREG(m)) t.kind = Kind::kRegular;
    else if (S_ISCHR(m) || S_ISFIFO(m)) t.kind = Kind::kStream;
    else throw ConfigError(name + ": is a block device or socket; refusing to write to it");
  } else if (errno == ENOTDIR) {
    throw ConfigError(name + ": a parent of the path is a file, not a directory");
  } else if (errno == ENOENT) {
    const fs::path parent = fs::path(t.path).parent_path();
    if (!parent.empty()) {
      std::error_code ec;
      fs::create_directories(parent, ec);
      if (ec || !fs::is_directory(parent))
        throw ConfigError(name + ": cannot create the directory " + check::quote(parent.string()) + ": " +
                          (ec ? ec.message() : std::string("a parent is a file, not a directory")));
    }
  } else {
    throw ConfigError(name + ": cannot access: " + std::strerror(errno));
  }
  if (t.kind != Kind::kNew) {
    for (const std::string& in : inputs) {
      struct stat ist {};
      if (in.empty() || ::stat(in.c_str(), &ist) != 0) continue;
      if (ist.st_dev == t.st.st_dev && ist.st_ino == t.st.st_ino)
        throw ConfigError(name + ": is the same file as the input " + check::quote(in) +
                          "; refusing to overwrite an input");
    }
  }
  return t;
}

}  // namespace

void check_output_path(const std::string& path, const std::vector<std::string>& inputs, std::string_view what) {
  (void)resolve(path, inputs, what);
}

void write_output_file(const std::string& path, std::string_view text, const std::vector<std::string>& inputs,
                       std::string_view what) {
  const Target t = resolve(path, inputs, what);
  if (t.kind == Kind::kStream) {
    // Character device or FIFO: write through in place. O_NONBLOCK so that a FIFO without a
    // reader fails (ENXIO) instead of blocking forever; blocking writes afterwards.
    const int fd = ::open(t.path.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
      const int e = errno;
      if (e == ENXIO) throw ConfigError(std::string(what) + " " + check::quote(path) + ": is a FIFO with no reader");
      throw ConfigError(std::string(what) + " " + check::quote(path) + ": cannot open for writing: " + std::strerror(e));
    }
    const int fl = ::fcntl(fd, F_GETFL);
    if (fl >= 0) ::fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    try {
      write_all(fd, text, path);
    } catch (...) {
      ::close(fd);
      throw;
    }
    ::close(fd);
    return;
  }
  TempFile tmp(t.path);
  const mode_t mode = t.kind == Kind::kRegular ? static_cast<mode_t>(t.st.st_mode & 07777) : new_file_mode();
  ::fchmod(tmp.fd(), mode);
  write_all(tmp.fd(), text, path);
  if (::fsync(tmp.fd()) != 0 && errno != EINVAL && errno != EROFS)
    throw std::runtime_error(check::quote(path) + ": write failed (fsync): " + std::strerror(errno));
  tmp.commit(t.path);
}

int output_temp_files_in_flight() { return g_in_flight.load(); }

RemovedOnSignal::RemovedOnSignal(const std::string& directory) {
  install_handlers();
  if (directory.size() >= PATH_MAX) throw ConfigError(check::quote(directory) + ": path too long");
  slot_ = claim_slot();
  if (slot_ < 0) throw std::runtime_error("too many staging directories in flight (" + std::to_string(kSlots) + ")");
  activate_slot(slot_, directory.c_str(), directory.size() + 1, true);
}

RemovedOnSignal::~RemovedOnSignal() { free_slot(slot_); }

}  // namespace r2r::io
