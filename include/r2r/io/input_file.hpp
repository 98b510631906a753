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

/// The whole file, read in binary. Throws ConfigError "path: ..." when it is missing, unreadable,
/// a directory, or longer than max_bytes (reading stops there, so /dev/zero or a FIFO that never
/// ends is refused instead of read forever). `what` names the file kind ("scenario file").
std::string read_input_file(const std::string& path, std::size_t max_bytes, std::string_view what);

/// The 1-based line and column of the first byte that is not well-formed UTF-8 (RFC 3629: no
/// overlong forms, no surrogates, nothing above U+10FFFF), or nullopt when the text is valid.
struct Utf8Error {
  std::size_t line = 1, column = 1;
};
std::optional<Utf8Error> find_invalid_utf8(std::string_view text);

}  // namespace r2r::io
