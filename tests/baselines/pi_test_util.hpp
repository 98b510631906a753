// Helpers of the PI tests: the gains of every loop in one call.
#pragma once
#include "r2r/pi.hpp"

namespace r2r_test {

/// PiSettings with kp, ki, kv the same on every roller; everything else the default.
inline r2r::PiSettings pi_gains(double kp, double ki, double kv) {
  r2r::PiSettings s;
  s.kp = {kp};
  s.ki = {ki};
  s.kv = {kv};
  return s;
}

}  // namespace r2r_test
