// vmap_sim_snapshot: renders one view of a world to a PNG (for the README frames and for looking
// at a world while writing it). Not installed.
//   vmap_sim_snapshot WORLD.yaml X Y THETA OUT.png [--color] [--scale S] [--time T] [--dead LAMP]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/sim/renderer.h"
#include "libmap/sim/world.h"

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(
        stderr,
        "usage: %s WORLD.yaml X Y THETA OUT.png [--color] [--scale S] [--time T] [--dead LAMP]\n",
        argv[0]);
    return 2;
  }
  auto world = vmap::sim::LoadWorld(argv[1]);
  if (!world.ok()) {
    std::fprintf(stderr, "%s\n", world.status().ToString().c_str());
    return 1;
  }
  vmap::sim::FrameEffects fx;
  fx.noise_sigma = 1.0;
  double scale = 1.0, t = 0.0;
  for (int i = 6; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--color") {
      fx.color = true;
    } else if (a == "--scale" && i + 1 < argc) {
      scale = std::atof(argv[++i]);
    } else if (a == "--time" && i + 1 < argc) {
      t = std::atof(argv[++i]);
    } else if (a == "--dead" && i + 1 < argc) {
      const int b = world->FindBulb(argv[++i]);
      if (b < 0) {
        std::fprintf(stderr, "no light named %s\n", argv[i]);
        return 1;
      }
      world->bulbs[size_t(b)].dead_from = 0.0;
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  vmap::sim::SimCamera cam = vmap::sim::DefaultSimCamera();
  cam.intrinsics.width = int(cam.intrinsics.width * scale);
  cam.intrinsics.height = int(cam.intrinsics.height * scale);
  cam.intrinsics.fx *= scale;
  cam.intrinsics.fy *= scale;
  cam.intrinsics.cx = (cam.intrinsics.width - 1) / 2.0;
  cam.intrinsics.cy = (cam.intrinsics.height - 1) / 2.0;
  vmap::sim::Renderer renderer(*world, cam);
  const vmap::Pose2 pose{std::atof(argv[2]), std::atof(argv[3]), std::atof(argv[4])};
  auto png = vmap::EncodePng(renderer.Render(pose, t, fx));
  vmap::Status st = png.ok() ? vmap::WriteFileAtomic(argv[5], *png) : png.status();
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  return 0;
}
