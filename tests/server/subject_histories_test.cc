// SubjectHistories: the speed rule's per-stream map of subjects, its LRU
// order, and the bytes it holds per subject (measured: every operator new of
// this binary is counted).
#include "server/subject_histories.h"

#include <malloc.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <new>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace {
std::atomic<int64_t> g_live_bytes{0};
std::atomic<int64_t> g_live_blocks{0};
/// The counting header in front of every block (not part of the figures).
constexpr std::size_t kHeader = 16;
}  // namespace

// Counting replacements of the global allocation functions (sized delete
// carries the size; unsized delete reads it from a header).
void* operator new(std::size_t n) {
  void* p = std::malloc(n + kHeader);
  if (p == nullptr) throw std::bad_alloc();
  *static_cast<std::size_t*>(p) = n;
  g_live_bytes += static_cast<int64_t>(n);
  ++g_live_blocks;
  return static_cast<char*>(p) + kHeader;
}
void operator delete(void* p) noexcept {
  if (p == nullptr) return;
  char* base = static_cast<char*>(p) - kHeader;
  g_live_bytes -= static_cast<int64_t>(*reinterpret_cast<std::size_t*>(base));
  --g_live_blocks;
  std::free(base);
}
void operator delete(void* p, std::size_t) noexcept { operator delete(p); }

namespace jointlimits::server {
namespace {

TEST(SubjectHistories, NewSubjectsStartWithoutAFrame) {
  SubjectHistories h(4);
  EXPECT_EQ(h.Find("set", "a", 3), nullptr);
  SpeedHistory* a = h.Use("set", "a", 3);
  ASSERT_NE(a, nullptr);
  EXPECT_FALSE(a->has_frame);
  a->has_frame = true;
  a->time_us = 42;
  a->rotations[11] = 0.5f;
  const SpeedHistory* found = h.Find("set", "a", 3);
  ASSERT_EQ(found, a);
  EXPECT_EQ(found->time_us, 42);
  // The same subject on another set, and the empty subject, are others.
  EXPECT_EQ(h.Find("other", "a", 3), nullptr);
  EXPECT_EQ(h.Find("set", "", 3), nullptr);
  EXPECT_FALSE(h.Use("set", "", 3)->has_frame);
  EXPECT_EQ(h.size(), 2u);
}

TEST(SubjectHistories, AnotherJointCountDropsTheHistory) {
  SubjectHistories h(4);
  SpeedHistory* a = h.Use("set", "a", 3);
  a->has_frame = true;
  EXPECT_EQ(h.Find("set", "a", 4), nullptr);  // the set was replaced
  EXPECT_NE(h.Find("set", "a", 3), nullptr);
  SpeedHistory* b = h.Use("set", "a", 4);
  EXPECT_FALSE(b->has_frame);
  b->rotations[15] = 1.0f;  // room for 4 joints
  b->status[3] = 1;
  EXPECT_EQ(h.size(), 1u);
}

TEST(SubjectHistories, TheLeastRecentlyUsedIsDroppedFirst) {
  SubjectHistories h(3);
  for (const char* s : {"a", "b", "c"}) h.Use("set", s, 1)->has_frame = true;
  h.Use("set", "a", 1);                       // a is the most recent: b c a
  EXPECT_NE(h.Find("set", "b", 1), nullptr);  // Find does not refresh
  h.Use("set", "d", 1)->has_frame = true;     // drops b: c a d
  EXPECT_EQ(h.Find("set", "b", 1), nullptr);
  EXPECT_EQ(h.evictions(), 1u);
  EXPECT_FALSE(h.Use("set", "b", 1)->has_frame);  // drops c: a d b
  EXPECT_EQ(h.Find("set", "c", 1), nullptr);
  EXPECT_TRUE(h.Find("set", "a", 1)->has_frame);
  EXPECT_TRUE(h.Find("set", "d", 1)->has_frame);
  EXPECT_EQ(h.size(), 3u);
  EXPECT_EQ(h.evictions(), 2u);
}

TEST(SubjectHistories, AFullMapReusesStorageAndStaysBounded) {
  SubjectHistories h(100);
  for (int i = 0; i < 100; ++i) h.Use("set", absl::StrCat("warm-", i), 30);
  const int64_t before = g_live_bytes.load();
  for (int i = 0; i < 5000; ++i) {
    h.Use("set", absl::StrCat("s-", i % 1000), 30)->has_frame = true;
  }
  EXPECT_EQ(h.size(), 100u);
  // Same joint count and short names: evictions reuse every buffer.
  EXPECT_EQ(g_live_bytes.load(), before);
}

/// Heap bytes held per subject: with the names and joint count of a game
/// server (set "human_skeleton", subjects "avatar-123456", 30 joints, and
/// the 24-joint example set), by counted operator new, and by glibc's
/// mallinfo2 where it reports (with malloc's own overhead).
TEST(SubjectHistories, BytesPerSubject) {
  for (size_t joints : {1u, 24u, 30u, 256u}) {
    const size_t n = 4096;
    const int64_t counted0 = g_live_bytes.load();
    const int64_t blocks0 = g_live_blocks.load();
    const size_t heap0 = mallinfo2().uordblks;
    auto h = std::make_unique<SubjectHistories>(n);
    for (size_t i = 0; i < n; ++i) {
      h->Use("human_skeleton", absl::StrCat("avatar-", 100000 + i), joints);
    }
    const double counted =
        static_cast<double>(g_live_bytes.load() - counted0) / n;
    const double blocks =
        static_cast<double>(g_live_blocks.load() - blocks0) / n;
    // Less this binary's counting header in front of every block.
    const double heap =
        (static_cast<double>(mallinfo2().uordblks) - heap0) / n -
        static_cast<double>(kHeader) * blocks;
    std::printf(
        "bytes per subject, %zu joints: %.0f allocated in %.1f blocks "
        "(%.0f with malloc's overhead, glibc mallinfo2)\n",
        joints, counted, blocks, heap);
    // The rotations (16 B per joint) and flags (1 B) plus a fixed part:
    // the list node, the map's slot at its load factor.
    EXPECT_GE(counted, 17.0 * joints);
    EXPECT_LE(counted, 17.0 * joints + 400.0);
    h.reset();
    EXPECT_EQ(g_live_bytes.load(), counted0);
  }
}

}  // namespace
}  // namespace jointlimits::server
