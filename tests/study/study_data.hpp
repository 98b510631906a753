#pragma once
// The study tests' data folder (tests/study/data) and its smallest suite.
#include <string>

namespace study_data {

inline const std::string kData = std::string(R2R_SOURCE_DIR) + "/tests/study/data";
inline const std::string kTiny = kData + "/tiny.toml";

}  // namespace study_data
