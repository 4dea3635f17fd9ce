// vmap_make_sample DIR [FRAMES]: writes a small synthetic teach sequence (frames/, camera.yaml,
// odometry.csv) for the demo and for trying mapctl without a camera.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tests/support/synthetic.h"

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::fprintf(argc < 2 ? stderr : stdout, "usage: vmap_make_sample DIR [FRAMES]\n");
    return argc < 2 ? 2 : 0;
  }
  vmap::testing::SyntheticOptions o;
  o.frames = argc > 2 ? std::atoi(argv[2]) : 24;
  o.width = 320;
  o.height = 240;
  if (o.frames < 1 || o.frames > 1000) {
    std::fprintf(stderr, "vmap_make_sample: FRAMES must be 1..1000\n");
    return 2;
  }
  vmap::testing::WriteSyntheticSequence(argv[1], o);
  std::printf("wrote %d frames to %s/frames with camera.yaml and odometry.csv\n", o.frames, argv[1]);
  return 0;
}
