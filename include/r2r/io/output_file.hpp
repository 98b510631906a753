#pragma once
// Writing output files safely: the one mechanism every command that writes uses (docs/csv.md,
// "How output files are written").
//
//  - An output that is the same file as an input (same device and inode, also through symlinks
//    or hard links) is refused: ConfigError, before anything is written.
//  - An empty path, a directory, a path under a regular file, a socket or a block device is
//    refused: ConfigError naming the path and the rule.
//  - A symlink is written through: its final target is replaced, the link itself stays.
//    A /proc link without a path (/dev/stdout -> /proc/self/fd/1 -> "pipe:[...]") that reaches a
//    pipe or a character device is written through in place like a FIFO.
//  - A character device (/dev/null, /dev/stdout) or a FIFO is written through in place (opened
//    for writing, never created, renamed over or truncated by rename); a FIFO without a reader
//    is refused rather than waited on.
//  - A regular file (or a new one) is written to a temporary file created exclusively
//    (mkstemp, O_EXCL) beside the target, flushed and fsync'ed, and only then renamed over the
//    target: a reader sees the old file or the complete new one. The temporary file is removed
//    on every exit path: exceptions, and SIGINT/SIGTERM/SIGHUP (a handler unlinks the temporary
//    files in flight, then the signal's previous disposition runs).
//  - Missing parent directories are created.
// ConfigError is the user's path (exit status 2 in the tool); std::runtime_error is a failure of
// the machine during the write (disk full, I/O error).
#include <string>
#include <string_view>
#include <vector>

namespace r2r::io {

/// Checks, before any work, that `path` can be written as an output and is none of `inputs`
/// (inputs that do not exist are ignored). `what` names the option in messages ("--out").
/// Creates missing parent directories. Throws ConfigError.
void check_output_path(const std::string& path, const std::vector<std::string>& inputs = {},
                       std::string_view what = "output");

/// Writes `text` to `path` by the rules above (check_output_path first). Throws ConfigError for a
/// refused path, std::runtime_error when the write itself fails; the target is then unchanged.
void write_output_file(const std::string& path, std::string_view text, const std::vector<std::string>& inputs = {},
                       std::string_view what = "output");

/// The number of temporary files currently in flight (tests: 0 after every write).
int output_temp_files_in_flight();

/// While it lives, `directory` (a staging directory: `r2r study` and `r2r paper` write into one
/// beside --out) is removed with its contents, three levels deep, by the SIGINT/SIGTERM/SIGHUP
/// handler above before the signal's previous disposition runs. Destruction ends the guard;
/// removing the directory on the normal paths stays the owner's job.
class RemovedOnSignal {
 public:
  explicit RemovedOnSignal(const std::string& directory);
  ~RemovedOnSignal();
  RemovedOnSignal(const RemovedOnSignal&) = delete;
  RemovedOnSignal& operator=(const RemovedOnSignal&) = delete;

 private:
  int slot_ = -1;
};

}  // namespace r2r::io
