// A build without the CUDA backend (R2R_CUDA off or no nvcc): no engine. MppiSettings::validate
// already refuses backend = "cuda" here (mppi_cuda_compiled() is false); these keep the link
// whole and fail clearly if reached anyway.
#include "engine.hpp"
#include "r2r/error.hpp"

#if !defined(R2R_HAVE_CUDA)
namespace r2r::mppi_cuda {

int cuda_device_count(std::string* why) {
  if (why) *why = "this build has no CUDA backend (configure with -DR2R_CUDA=ON where nvcc is installed)";
  return 0;
}

std::string cuda_device_name() {
  std::string why;
  cuda_device_count(&why);
  return "none: " + why;
}

std::unique_ptr<Engine> make_cuda_engine(const EngineConfig&) {
  throw ConfigError("mppi.backend: \"cuda\" needs a build with the CUDA backend (configure with -DR2R_CUDA=ON "
                    "where nvcc is installed); this build has backend = \"cpu\" only");
}

}  // namespace r2r::mppi_cuda
#endif
