#include "libmap/core/files.h"

#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>

namespace vmap {
namespace {

namespace fs = std::filesystem;

TEST(NaturalLess, OrdersNumbersByValue) {
  std::vector<std::string> v = {"img10.png", "img2.png", "img1.png", "img01.png", "a.png", "img100.png", "img9b.png"};
  std::sort(v.begin(), v.end(), NaturalLess);
  EXPECT_EQ(v, (std::vector<std::string>{"a.png", "img1.png", "img01.png", "img2.png", "img9b.png",
                                          "img10.png", "img100.png"}));
  EXPECT_FALSE(NaturalLess("x", "x"));
  EXPECT_TRUE(NaturalLess("frame_99999999999999999999", "frame_100000000000000000000"));
}

TEST(ListFilesNatural, FiltersByExtensionCaseInsensitive) {
  const fs::path dir = fs::path(::testing::TempDir()) / "vmap_files_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "sub.png");
  for (const char* n : {"b10.PNG", "b2.jpg", "b1.jpeg", "notes.txt"}) std::ofstream(dir / n) << "x";
  auto files = ListFilesNatural(dir, {".png", ".jpg", ".jpeg"});
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 3u);
  EXPECT_EQ((*files)[0].filename(), "b1.jpeg");
  EXPECT_EQ((*files)[1].filename(), "b2.jpg");
  EXPECT_EQ((*files)[2].filename(), "b10.PNG");
  EXPECT_EQ(ListFilesNatural(dir / "missing", {".png"}).status().code(), StatusCode::kNotFound);
}

TEST(Files, ReadAndAtomicWrite) {
  const fs::path p = fs::path(::testing::TempDir()) / "vmap_atomic.bin";
  ASSERT_TRUE(WriteFileAtomic(p, std::string("a\0b", 3)).ok());
  auto bytes = ReadFileBytes(p);
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(*bytes, std::string("a\0b", 3));
  EXPECT_EQ(ReadFileBytes(p.string() + ".nope").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace vmap
