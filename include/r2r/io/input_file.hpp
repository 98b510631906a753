#pragma once
// Reading input files (scenarios, torque CSVs) with a size cap, and UTF-8 validation of text
// before it reaches the TOML parser (docs/scenarios.md, "Limits").
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace r2r::io {

/// Largest scenario file read [bytes] (16 MiB; the paper's files are ~2 KiB).
inline constexpr std::size_t kMaxScenarioBytes = std::size_t{16} << 20;
/// Largest torque CSV read [bytes] (64 MiB); it may also hold at most 1e7 rows.
inline constexpr std::size_t kMaxTorqueCsvBytes = std::size_t{64} << 20;

/// How long a read of an input that is not a regular file (a FIFO, a pipe, a device) waits for each
/// piece of data [ms] before it is refused: 10 s, or R2R_INPUT_WAIT_S seconds (0.001 to 3600).
inline constexpr int kInputWaitMs = 10000;
/// kInputWaitMs, or R2R_INPUT_WAIT_S when set (ConfigError when it is not a number in range).
int input_wait_ms();

/// The whole file, read in binary. Throws ConfigError "path: ..." when it is missing, unreadable,
/// a directory, or longer than max_bytes (reading stops there, so /dev/zero or a FIFO that never
/// ends is refused instead of read forever). `what` names the file kind ("scenario file").
/// The file is opened without blocking: a FIFO without a writer (or any input that is not a regular
/// file and sends nothing) is refused after `wait_ms` (< 0: input_wait_ms()) without data, instead of
/// blocking forever; with `regular_only`, anything but a regular file is refused at once.
std::string read_input_file(const std::string& path, std::size_t max_bytes, std::string_view what,
                            int wait_ms = -1, bool regular_only = false);

/// The 1-based line and column of the first byte that is not well-formed UTF-8 (RFC 3629: no
/// overlong forms, no surrogates, nothing above U+10FFFF), or nullopt when the text is valid.
struct Utf8Error {
  std::size_t line = 1, column = 1;
};
std::optional<Utf8Error> find_invalid_utf8(std::string_view text);

}  // namespace r2r::io
