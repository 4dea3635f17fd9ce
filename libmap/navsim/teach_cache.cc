#include "libmap/navsim/teach_cache.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"

namespace vmap::navsim::testing {
namespace {

namespace fs = std::filesystem;

// The test executable: its name and a hash of its path (one cache per build folder), and its
// modification time (any change of the code it links relinks it, and maps built by the old code
// are not reused).
struct ExecutableStamp {
  std::string prefix;  // "vmap_navsim_cache_<name>_<path hash>_"
  std::string stamp;   // prefix + mtime
};

ExecutableStamp Stamp() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  ExecutableStamp s;
  s.prefix = "vmap_navsim_cache_" + (ec ? std::string("unknown") : exe.filename().string()) + "_" +
             Sha256Hex(exe.string()).substr(0, 8) + "_";
  const auto mtime = fs::last_write_time(exe, ec);
  s.stamp = s.prefix + std::to_string(ec ? 0LL : static_cast<long long>(mtime.time_since_epoch().count()));
  return s;
}

// Removes the caches of earlier builds of this executable (same path, older binary) that nobody
// has touched for an hour: each holds about 50 MB per world.
void RemoveStaleCaches(const fs::path& temp, const ExecutableStamp& s) {
  std::error_code ec;
  const auto now = fs::file_time_type::clock::now();
  for (const auto& e : fs::directory_iterator(temp, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(s.prefix, 0) != 0 || name == s.stamp) continue;
    const auto age = now - fs::last_write_time(e.path(), ec);
    if (!ec && age > std::chrono::hours(1)) fs::remove_all(e.path(), ec);
  }
}

// File lock held for the lifetime of the object.
class FileLock {
 public:
  explicit FileLock(const fs::path& path) : fd_(::open(path.c_str(), O_CREAT | O_RDWR, 0644)) {
    if (fd_ >= 0) ::flock(fd_, LOCK_EX);
  }
  ~FileLock() {
    if (fd_ >= 0) {
      ::flock(fd_, LOCK_UN);
      ::close(fd_);
    }
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_;
};

}  // namespace

fs::path WorldFile(const std::string& world) {
  return fs::path(VMAP_SOURCE_DIR) / "data" / "worlds" / (world + ".yaml");
}

TeachMaps CachedTeachMaps(const std::string& world, double fps, double max_seconds, int64_t map_frames) {
  const fs::path world_file = WorldFile(world);
  auto bytes = ReadFileBytes(world_file);
  EXPECT_TRUE(bytes.ok()) << bytes.status().ToString();
  if (!bytes.ok()) return {};
  char key[160];
  std::snprintf(key, sizeof key, "%s_%.2f_%.1f_%s", world.c_str(), fps, max_seconds,
                Sha256Hex(*bytes).substr(0, 12).c_str());
  std::string name = key;
  if (map_frames > 0) name += "_m" + std::to_string(map_frames);
  const ExecutableStamp stamp = Stamp();
  const fs::path root = fs::path(::testing::TempDir()) / stamp.stamp;
  const fs::path dir = root / name;
  if (!fs::exists(root)) RemoveStaleCaches(::testing::TempDir(), stamp);
  fs::create_directories(root);
  FileLock lock(dir.string() + ".lock");
  const fs::path done = dir / "done";
  TeachMapsOptions o;
  o.world_file = world_file;
  o.out_dir = dir;
  o.fps = fps;
  o.speed = 0.3;
  o.max_seconds = max_seconds;
  o.map_frames = map_frames;
  o.seed = 7;
  o.reference_frames = true;
  TeachMaps maps;
  if (!fs::exists(done)) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    auto made = RecordTeachMaps(o);
    EXPECT_TRUE(made.ok()) << made.status().ToString();
    if (!made.ok()) return {};
    maps = *made;
    std::ofstream out(done);
    // Full precision: a test reading the length back starts part-way at the same place as the
    // process that recorded it (the closed loop is sensitive to a start moved by 0.2 um).
    out.precision(17);
    out << maps.frames << "\t" << maps.path_length_m << "\n";
    for (const auto& m : maps.maps) out << KeyFamilyName(m.family) << "\t" << m.key_images << "\t" << m.map.string() << "\n";
    return maps;
  }
  // Read back what the first process built.
  std::ifstream in(done);
  maps.recording = dir / "rec";
  std::string line;
  std::getline(in, line);
  long long frames = 0;
  std::sscanf(line.c_str(), "%lld\t%lf", &frames, &maps.path_length_m);
  maps.frames = frames;
  while (std::getline(in, line)) {
    const size_t a = line.find('\t'), b = line.find('\t', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    auto f = ParseKeyFamily(line.substr(0, a));
    EXPECT_TRUE(f.ok()) << line;
    if (!f.ok()) continue;
    TeachMap m;
    m.family = *f;
    m.key_images = std::stoll(line.substr(a + 1, b - a - 1));
    m.map = line.substr(b + 1);
    maps.maps.push_back(m);
  }
  return maps;
}

}  // namespace vmap::navsim::testing
