// File helpers shared by the importers: whole-file reads with errors that name the file, and the
// natural ordering of frame file names ("img2" before "img10").
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "libmap/core/status.h"

namespace vmap {

// Reads the whole file as bytes.
StatusOr<std::string> ReadFileBytes(const std::filesystem::path& path);

// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
Status WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes);

// Compares strings with runs of digits ordered by their numeric value ("a2" < "a10").
// Ties on numeric value are broken by the digit string (fewer leading zeros first), then bytes.
bool NaturalLess(const std::string& a, const std::string& b);

// The regular files in `dir` whose extension (case-insensitive) is one of `extensions`
// (given lower case with the dot, e.g. ".png"), in natural order of their file names.
StatusOr<std::vector<std::filesystem::path>> ListFilesNatural(
    const std::filesystem::path& dir, const std::vector<std::string>& extensions);

}  // namespace vmap
