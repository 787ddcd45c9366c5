#include "algo/core/assert.h"
#include "algo/core/camera.h"
#include "algo/core/result.h"

#include <cstdio>
#include <cstdlib>

namespace fm {

const char* error_code_name(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::kInvalidArgument: return "invalid argument";
    case ErrorCode::kParse: return "parse error";
    case ErrorCode::kIo: return "i/o error";
    case ErrorCode::kUnsupported: return "unsupported";
    case ErrorCode::kOutOfRange: return "out of range";
    case ErrorCode::kNotFound: return "not found";
    case ErrorCode::kBoundaryTooClose: return "boundary too close";
    case ErrorCode::kNumerical: return "numerical failure";
    case ErrorCode::kCorrupt: return "corrupt";
  }
  return "unknown error";
}

const char* depth_encoding_name(DepthEncoding e) noexcept {
  switch (e) {
    case DepthEncoding::kKinectDisparity11: return "kinect_disparity11";
    case DepthEncoding::kMillimetres: return "millimetres";
  }
  return "unknown";
}

namespace detail {
// The one place algo/ writes anything: a bug report on the way to abort().
void assert_fail(const char* cond, const char* msg, const char* file, int line) noexcept {
  std::fprintf(stderr, "facemorph: internal error: %s (%s) at %s:%d\n", msg, cond, file, line);
  std::abort();
}
}  // namespace detail

}  // namespace fm
