#include <gtest/gtest.h>
TEST(LinkPlaceholder, Empty) {}
