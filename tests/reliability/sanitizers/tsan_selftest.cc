// Self-test of tsan_annotations.cc, run by scripts/sanitizers.sh before the
// TSan tests: with the annotations, correctly locked code must give no
// report (mutex, await, condvar), and a real race must still be reported
// (racy). Usage: tsan_selftest mutex|await|condvar|racy
#include <cstdio>
#include <cstring>
#include <deque>
#include <thread>

#include "absl/synchronization/mutex.h"

namespace {

constexpr int kIterations = 20000;

int Mutex(bool racy) {
  absl::Mutex mu;
  long counter = 0;
  auto work = [&](bool locked) {
    for (int i = 0; i < kIterations; ++i) {
      if (locked) {
        absl::MutexLock lock(&mu);
        ++counter;
      } else {
        ++counter;  // the race
      }
    }
  };
  std::thread a(work, true);
  std::thread b(work, !racy);
  a.join();
  b.join();
  std::printf("counter %ld\n", counter);
  return 0;
}

int Await() {
  absl::Mutex mu;
  std::deque<int> queue;
  long sum = 0;
  std::thread consumer([&] {
    for (int i = 0; i < kIterations; ++i) {
      absl::MutexLock lock(&mu);
      mu.Await(absl::Condition(
          +[](std::deque<int>* q) { return !q->empty(); }, &queue));
      sum += queue.front();
      queue.pop_front();
    }
  });
  for (int i = 0; i < kIterations; ++i) {
    absl::MutexLock lock(&mu);
    queue.push_back(i);
  }
  consumer.join();
  std::printf("sum %ld\n", sum);
  return 0;
}

int CondVar() {
  absl::Mutex mu;
  absl::CondVar cv;
  int value = 0;
  bool ready = false;
  std::thread waiter([&] {
    absl::MutexLock lock(&mu);
    while (!ready) cv.WaitWithTimeout(&mu, absl::Milliseconds(50));
    std::printf("value %d\n", value);
  });
  {
    absl::MutexLock lock(&mu);
    value = 42;
    ready = true;
  }
  cv.Signal();
  waiter.join();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const char* mode = argc > 1 ? argv[1] : "";
  if (std::strcmp(mode, "mutex") == 0) return Mutex(false);
  if (std::strcmp(mode, "racy") == 0) return Mutex(true);
  if (std::strcmp(mode, "await") == 0) return Await();
  if (std::strcmp(mode, "condvar") == 0) return CondVar();
  std::fprintf(stderr, "usage: %s mutex|await|condvar|racy\n", argv[0]);
  return 2;
}
