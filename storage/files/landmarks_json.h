// Landmark files: {"left_eye":[x,y,z], "right_eye":[x,y,z], "nose_tip":[x,y,z], "chin":[x,y,z]},
// metres, in the frame of the mesh they belong to; left and right are the subject's
// (DESIGN "File formats elsewhere").
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "algo/core/result.h"
#include "algo/core/types.h"

namespace fm {

inline constexpr std::uintmax_t kLandmarksMaxFileBytes = std::uintmax_t{1} << 20;  // read_landmarks_json: 1 MiB

// Parses a landmark object. Keys other than the four are ignored; each of the four must be an
// array of exactly three finite JSON numbers (integers are fine).
// Errors (kParse, one line starting "landmarks: ", naming the key where there is one): invalid
// JSON, top level not an object, missing key, not an array, wrong length, non-number element,
// non-finite value (such as 1e999). Cost O(text). Allocates: the JSON tree. Thread-safe: yes.
[[nodiscard]] Result<FaceLandmarks> parse_landmarks_json(std::string_view text);

// Reads the file (at most kLandmarksMaxFileBytes, else kOutOfRange; kIo if unreadable), then
// parse_landmarks_json().
[[nodiscard]] Result<FaceLandmarks> read_landmarks_json(const std::filesystem::path& path);

// Deterministic text with the four keys in the order above, each coordinate with max_digits10
// (17) significant digits so parse_landmarks_json() returns the same bits. A non-finite
// coordinate has no JSON spelling and is written as null (which the parser rejects).
std::string landmarks_to_json(const FaceLandmarks& landmarks);

// Writes landmarks_to_json() atomically (write_file_atomic in atomic_write.h): on failure an
// existing file is untouched and no temp file remains. Errors: kInvalidArgument (a coordinate
// is not finite; nothing is written), kIo (with strerror).
[[nodiscard]] Status write_landmarks_json(const std::filesystem::path& path, const FaceLandmarks& landmarks);

}  // namespace fm
