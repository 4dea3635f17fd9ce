#include "libmap/daemon/teleop.h"

#include <gtest/gtest.h>
#include <unistd.h>

namespace vmap {
namespace {

using K = TeleopKey;

TEST(KeyDecoderTest, ArrowsLettersAndSplitSequences) {
  KeyDecoder d;
  EXPECT_EQ(d.Feed("\x1b[A\x1b[B\x1b[C\x1b[D"),
            (std::vector<K>{K::kUp, K::kDown, K::kRight, K::kLeft}));
  EXPECT_EQ(d.Feed("wasd q"),
            (std::vector<K>{K::kUp, K::kLeft, K::kDown, K::kRight, K::kHalt, K::kQuit}));
  EXPECT_TRUE(d.Feed("\x1b").empty());  // split across reads
  EXPECT_TRUE(d.Feed("[").empty());
  EXPECT_EQ(d.Feed("A"), (std::vector<K>{K::kUp}));
  EXPECT_EQ(d.Feed("\x1bOB"), (std::vector<K>{K::kDown}));  // application cursor mode
  EXPECT_TRUE(d.Feed("xyz\x1b[5~").empty());
}

TEST(TeleopStateTest, KeysStepTheSetpointAndJoystickSetsIt) {
  TeleopState s(0.3, 0.5, 5);
  auto key = [](K k) {
    TeleopEvent e;
    e.key = k;
    return e;
  };
  s.Apply(key(K::kUp));
  s.Apply(key(K::kUp));
  EXPECT_NEAR(s.v(), 0.12, 1e-12);
  for (int i = 0; i < 10; ++i) s.Apply(key(K::kUp));
  EXPECT_NEAR(s.v(), 0.3, 1e-12);  // capped at the teach speed
  s.Apply(key(K::kLeft));
  EXPECT_NEAR(s.omega(), 0.1, 1e-12);
  s.Apply(key(K::kHalt));
  EXPECT_EQ(s.v(), 0.0);
  EXPECT_EQ(s.omega(), 0.0);
  s.Apply(key(K::kDown));
  EXPECT_NEAR(s.v(), -0.06, 1e-12);

  uint8_t forward[8] = {0, 0, 0, 0, 0x01, 0x80, 0x02, 1};  // axis 1 at -32767: stick forward
  auto e = DecodeJoystickEvent(forward);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, TeleopEvent::Kind::kAxis);
  EXPECT_EQ(e->value, -32767);
  s.Apply(*e);
  EXPECT_NEAR(s.v(), 0.3, 1e-9);
  uint8_t centre[8] = {0,    0,    0,    0,
                       0x10, 0x00, 0x82, 0};  // initial state, axis 0 within the dead zone
  e = DecodeJoystickEvent(centre);
  ASSERT_TRUE(e.has_value());
  s.Apply(*e);
  EXPECT_EQ(s.omega(), 0.0);
  uint8_t button[8] = {0, 0, 0, 0, 1, 0, 0x01, 0};
  e = DecodeJoystickEvent(button);
  ASSERT_TRUE(e.has_value());
  s.Apply(*e);
  EXPECT_EQ(s.v(), 0.0);
  s.Apply(key(K::kQuit));
  EXPECT_TRUE(s.quit());
}

TEST(TeleopInputTest, PipeKeysAndEndOfInput) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  auto t = OpenTeleop({p[0], "/dev/input/vmap-no-joystick"});  // a missing joystick is fine
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  auto none = (*t)->Poll(0);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  ASSERT_EQ(::write(p[1], "\x1b[Aq", 4), 4);
  auto keys = (*t)->Poll(100);
  ASSERT_TRUE(keys.ok());
  ASSERT_EQ(keys->size(), 2u);
  EXPECT_EQ((*keys)[1].key, K::kQuit);
  ::close(p[1]);
  auto end = (*t)->Poll(100);
  ASSERT_TRUE(end.ok());
  EXPECT_TRUE(end->empty());
  EXPECT_EQ((*t)->Describe(), "no input");
  ::close(p[0]);
}

}  // namespace
}  // namespace vmap
