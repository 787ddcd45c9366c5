// The fuzz targets' regression run in the normal build (fuzz_target.h): every seed and every
// input a fuzzer once crashed on, through the same bodies. GoogleTest's main runs the cases.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/fuzz/fuzz_target.h"

namespace fm::fuzz {

int replay_target(const char* name, TargetFn fn) {
  namespace fs = std::filesystem;
  int run = 0;
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = fs::path(FM_FUZZ_DIR) / kind / name;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.is_regular_file()) files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());  // deterministic order
    for (const fs::path& f : files) {
      std::ifstream in(f, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      SCOPED_TRACE(f.string());
      EXPECT_EQ(fn(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()), 0);
      ++run;
    }
  }
  return run;
}

}  // namespace fm::fuzz
