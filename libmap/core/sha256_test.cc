#include "libmap/core/sha256.h"

#include <string>

#include <gtest/gtest.h>

namespace vmap {
namespace {

// FIPS 180-4 / NIST example vectors.
TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, StreamingEqualsOneShot) {
  std::string data;
  for (int i = 0; i < 1000; ++i) data.push_back(char(i * 37));
  for (size_t chunk : {1u, 7u, 63u, 64u, 65u, 333u}) {
    Sha256 s;
    for (size_t i = 0; i < data.size(); i += chunk) s.Update(data.data() + i, std::min(chunk, data.size() - i));
    const auto d = s.Final();
    std::string hex;
    for (uint8_t b : d) {
      char buf[3];
      std::snprintf(buf, sizeof buf, "%02x", b);
      hex += buf;
    }
    EXPECT_EQ(hex, Sha256Hex(data)) << "chunk " << chunk;
  }
}

}  // namespace
}  // namespace vmap
