// Bounded input reading and UTF-8 validation (include/r2r/io/input_file.hpp).
#include "r2r/io/input_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "r2r/error.hpp"

namespace r2r::io {

std::string read_input_file(const std::string& path, std::size_t max_bytes, std::string_view what) {
  const std::string name = check::printable(path);
  if (path.empty()) throw ConfigError(std::string(what) + ": the path is empty");
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(name + ": is a directory, not a " + std::string(what));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f)
    throw ConfigError(name + ": cannot open " + std::string(what) + " (" + std::strerror(errno) + ")");
  std::string text;
  char buf[1 << 16];
  for (;;) {
    const std::size_t got = std::fread(buf, 1, sizeof buf, f.get());
    if (got > 0) {
      if (text.size() + got > max_bytes)
        throw ConfigError(name + ": " + std::string(what) + " is larger than the limit of " +
                          std::to_string(max_bytes) + " bytes");
      text.append(buf, got);
    }
    if (got < sizeof buf) {
      if (std::ferror(f.get())) throw ConfigError(name + ": cannot read " + std::string(what));
      break;
    }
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
