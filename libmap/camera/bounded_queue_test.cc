#include "libmap/camera/bounded_queue.h"

#include <gtest/gtest.h>

#include <thread>

namespace vmap {
namespace {

using Q = BoundedQueue<int>;

TEST(BoundedQueueTest, FifoDropOldestTimeoutAndClose) {
  Q q(2);
  EXPECT_EQ(q.PushDropOldest(1), 0);
  EXPECT_EQ(q.PushDropOldest(2), 0);
  EXPECT_EQ(q.PushDropOldest(3), 1);  // 1 dropped
  int v = 0;
  EXPECT_EQ(q.PopFor(std::chrono::milliseconds(0), &v), Q::PopResult::kItem);
  EXPECT_EQ(v, 2);
  EXPECT_EQ(q.PopFor(std::chrono::milliseconds(0), &v), Q::PopResult::kItem);
  EXPECT_EQ(v, 3);
  EXPECT_EQ(q.PopFor(std::chrono::milliseconds(20), &v), Q::PopResult::kTimeout);
  q.Push(4);
  q.Close();
  EXPECT_FALSE(q.Push(5));
  EXPECT_EQ(q.PopFor(std::chrono::milliseconds(0), &v), Q::PopResult::kItem);  // drained first
  EXPECT_EQ(v, 4);
  EXPECT_EQ(q.PopFor(std::chrono::milliseconds(1000), &v), Q::PopResult::kClosed);
}

TEST(BoundedQueueTest, PushBlocksWhileFullAndCloseWakesIt) {
  Q q(1);
  ASSERT_TRUE(q.Push(1));
  std::thread producer([&] { EXPECT_FALSE(q.Push(2)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(q.size(), 1u);
  q.Close();
  producer.join();
}

}  // namespace
}  // namespace vmap
