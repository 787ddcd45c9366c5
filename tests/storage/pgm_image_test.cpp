#include "storage/files/pgm_image.h"

#include <string>

#include <gtest/gtest.h>

namespace fm {
namespace {

TEST(Pgm8, ParsesAHeaderWithAComment) {
  const std::string bytes = std::string("P5\n# labels\n3 2\n255\n") + std::string("\x00\x01\x02\x03\x04\x05", 6);
  auto img = parse_pgm8(bytes);
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->width, 3);
  EXPECT_EQ(img->height, 2);
  ASSERT_EQ(img->pixels.size(), 6u);
  EXPECT_EQ(img->pixels[5], 5);
}

TEST(Pgm8, RefusesMalformedFiles) {
  for (const std::string& bad : {std::string("P2 3 2 255\n000000"), std::string("P5 3 2 65535\n000000000000"),
                                std::string("P5 3 2 255\n00000"), std::string("P5 3 2 255\n0000000"),
                                std::string("P5 3"), std::string("P5 99999 2 255\n"), std::string("")}) {
    auto img = parse_pgm8(bad);
    EXPECT_FALSE(img.ok()) << bad;
    if (!img.ok()) {
      EXPECT_EQ(img.error().message.rfind("pgm: ", 0), 0u);
    }
  }
}

}  // namespace
}  // namespace fm
