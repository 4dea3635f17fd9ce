// Test helper: ARCOS packets written as in ARCOS.md, e.g. Hex("FA FB 03 00 00 00").
#pragma once

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace vmap::arcos {

inline std::vector<uint8_t> Hex(const std::string& text) {
  std::istringstream in(text);
  std::vector<uint8_t> out;
  std::string tok;
  while (in >> tok) out.push_back(static_cast<uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}

}  // namespace vmap::arcos
