// ThreadSanitizer annotations for what Debian's uninstrumented libraries
// synchronize: absl::Mutex and absl::CondVar, and the hand-off of a gRPC
// batch from grpc_call_start_batch to its completion. Built and linked into
// the TSan executables by scripts/sanitizers.sh.
//
// Why: TSan knows synchronization only through instrumented code and the
// pthread functions it intercepts.
//
// 1. absl::Mutex is a futex-based lock in libabsl_synchronization.so, which
//    Debian builds without TSan (so without absl's own ABSL_TSAN_MUTEX_*
//    annotations). Every access the server makes under an absl::Mutex then
//    looks unsynchronized: TSan reported ~960 races in a 4-second run of the
//    concurrency test. This library defines the exported entry points that
//    the server, libgrpc, libgrpc++ and libgpr call (Mutex::Lock, Unlock,
//    TryLock, ReaderLock, ReaderUnlock, Await, AwaitWithTimeout,
//    AwaitWithDeadline, LockWhen and its timed forms, CondVar::Wait,
//    WaitWithTimeout, WaitWithDeadline) under their mangled names.
//    Linked into an executable ahead of libabsl, it is what the dynamic
//    linker binds those calls to; each forwards to the real function (dlsym
//    RTLD_NEXT) between the __tsan_mutex_* annotations absl makes in a TSan
//    build. (~Mutex is not annotated: TSan forgets a lock when its memory is
//    freed, and annotating the destruction as a write only races with the
//    last lock, ordered by a shared_ptr count inside libgrpc TSan cannot
//    see.) Await and LockWhen are re-implemented on Lock/Unlock and
//    absl::Condition::Eval (with a short timed wait between evaluations),
//    because absl evaluates the condition inside the uninstrumented library,
//    where TSan cannot see the lock held.
//
// 2. gRPC C++ is mostly inline code in headers, compiled into our binaries
//    and so instrumented. It fills a call's op set (CallOpSet, the
//    interceptor state, the message to receive into) when a batch starts
//    (StartRead/StartWrite/Finish -> Call::PerformOps -> grpc_call_start_batch)
//    and reads it back when the batch completes, on another thread, after
//    grpc_completion_queue_next (libgrpc++'s callback threads) returned its
//    tag. What orders the two is gRPC core's lock-free call combiner, which
//    TSan cannot see. gRPC's contract is exactly that a batch's completion
//    happens after its start, so: grpc_call_start_batch releases on the tag,
//    grpc_server_request_call / _registered_call release on theirs, and
//    grpc_completion_queue_next / _pluck acquire on the tag they return.
//
// What it cannot see: synchronization entirely inside libgrpc (its own
// atomics), which only matters for memory both sides touch in instrumented
// code; tsan.supp lists what remained, each with its reason.
#include <dlfcn.h>
#include <grpc/grpc.h>
#include <pthread.h>
#include <sanitizer/tsan_interface.h>
#include <time.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace {

// absl::Duration and absl::Time (a Duration since the Unix epoch) as passed
// by value: seconds, and quarter-nanosecond ticks in [0, 4e9); ticks ~0u is
// infinite.
struct Duration {
  int64_t hi;
  uint32_t lo;
};
constexpr uint32_t kInfiniteTicks = ~0u;

template <typename F>
F Real(std::atomic<void*>* slot, const char* name) {
  void* f = slot->load(std::memory_order_acquire);
  if (f == nullptr) {
    f = dlsym(RTLD_NEXT, name);
    if (f == nullptr) {
      std::fprintf(stderr, "tsan_absl_sync: %s not found: %s\n", name,
                   dlerror());
      std::abort();
    }
    slot->store(f, std::memory_order_release);
  }
  return reinterpret_cast<F>(f);
}

#define REAL(ret, sym, ...)                      \
  static std::atomic<void*> slot_##sym{nullptr}; \
  using fn_##sym = ret (*)(__VA_ARGS__);         \
  static fn_##sym real_##sym() { return Real<fn_##sym>(&slot_##sym, #sym); }

// Mangled names of absl (Debian's inline namespace "debian3").
REAL(void, _ZN4absl7debian35Mutex4LockEv, void*)
REAL(void, _ZN4absl7debian35Mutex6UnlockEv, void*)
REAL(bool, _ZN4absl7debian35Mutex7TryLockEv, void*)
REAL(void, _ZN4absl7debian35Mutex10ReaderLockEv, void*)
REAL(void, _ZN4absl7debian35Mutex12ReaderUnlockEv, void*)
REAL(bool, _ZNK4absl7debian39Condition4EvalEv, const void*)
REAL(void, _ZN4absl7debian37CondVar4WaitEPNS0_5MutexE, void*, void*)
REAL(bool, _ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE,
     void*, void*, Duration)

void Lock(void* mu) {
  __tsan_mutex_pre_lock(mu, 0);
  real__ZN4absl7debian35Mutex4LockEv()(mu);
  __tsan_mutex_post_lock(mu, 0, 0);
}

void Unlock(void* mu) {
  __tsan_mutex_pre_unlock(mu, 0);
  real__ZN4absl7debian35Mutex6UnlockEv()(mu);
  __tsan_mutex_post_unlock(mu, 0);
}

// Await: wakes on any Unlock (and at least every millisecond) to re-evaluate.
pthread_mutex_t g_wake_mu = PTHREAD_MUTEX_INITIALIZER;
pthread_cond_t g_wake = PTHREAD_COND_INITIALIZER;
std::atomic<int> g_awaiting{0};

void WakeAwaiters() {
  if (g_awaiting.load(std::memory_order_acquire) == 0) return;
  pthread_mutex_lock(&g_wake_mu);
  pthread_cond_broadcast(&g_wake);
  pthread_mutex_unlock(&g_wake_mu);
}

double NowSeconds() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

bool IsInfinite(Duration d) { return d.lo == kInfiniteTicks; }
double Seconds(Duration d) { return static_cast<double>(d.hi) + d.lo / 4e9; }

// Returns whether `cond` held; `deadline` in CLOCK_REALTIME seconds, or < 0
// for none. `mu` is held on entry and on return.
bool AwaitUntil(void* mu, const void* cond, double deadline) {
  auto eval = real__ZNK4absl7debian39Condition4EvalEv();
  while (!eval(cond)) {
    const double now = NowSeconds();
    if (deadline >= 0 && now >= deadline) return false;
    g_awaiting.fetch_add(1, std::memory_order_acq_rel);
    pthread_mutex_lock(&g_wake_mu);
    Unlock(mu);
    double until = now + 0.001;
    if (deadline >= 0 && deadline < until) until = deadline;
    timespec ts;
    ts.tv_sec = static_cast<time_t>(until);
    ts.tv_nsec =
        static_cast<long>((until - static_cast<double>(ts.tv_sec)) * 1e9);
    pthread_cond_timedwait(&g_wake, &g_wake_mu, &ts);
    pthread_mutex_unlock(&g_wake_mu);
    g_awaiting.fetch_sub(1, std::memory_order_acq_rel);
    Lock(mu);
  }
  return true;
}

}  // namespace

extern "C" {

void _ZN4absl7debian35Mutex4LockEv(void* mu) { Lock(mu); }

void _ZN4absl7debian35Mutex6UnlockEv(void* mu) {
  Unlock(mu);
  WakeAwaiters();
}

bool _ZN4absl7debian35Mutex7TryLockEv(void* mu) {
  __tsan_mutex_pre_lock(mu, __tsan_mutex_try_lock);
  const bool locked = real__ZN4absl7debian35Mutex7TryLockEv()(mu);
  __tsan_mutex_post_lock(
      mu, __tsan_mutex_try_lock | (locked ? 0 : __tsan_mutex_try_lock_failed),
      0);
  return locked;
}

void _ZN4absl7debian35Mutex10ReaderLockEv(void* mu) {
  __tsan_mutex_pre_lock(mu, __tsan_mutex_read_lock);
  real__ZN4absl7debian35Mutex10ReaderLockEv()(mu);
  __tsan_mutex_post_lock(mu, __tsan_mutex_read_lock, 0);
}

void _ZN4absl7debian35Mutex12ReaderUnlockEv(void* mu) {
  __tsan_mutex_pre_unlock(mu, __tsan_mutex_read_lock);
  real__ZN4absl7debian35Mutex12ReaderUnlockEv()(mu);
  __tsan_mutex_post_unlock(mu, __tsan_mutex_read_lock);
  WakeAwaiters();
}

// Mutex::Await(const Condition&)
void _ZN4absl7debian35Mutex5AwaitERKNS0_9ConditionE(void* mu,
                                                    const void* cond) {
  AwaitUntil(mu, cond, -1);
}

// Mutex::AwaitWithTimeout(const Condition&, Duration)
bool _ZN4absl7debian35Mutex16AwaitWithTimeoutERKNS0_9ConditionENS0_8DurationE(
    void* mu, const void* cond, Duration timeout) {
  return AwaitUntil(mu, cond,
                    IsInfinite(timeout) ? -1 : NowSeconds() + Seconds(timeout));
}

// Mutex::AwaitWithDeadline(const Condition&, Time)
bool _ZN4absl7debian35Mutex17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE(
    void* mu, const void* cond, Duration deadline) {
  return AwaitUntil(mu, cond, IsInfinite(deadline) ? -1 : Seconds(deadline));
}

// Mutex::LockWhen(const Condition&) and its timed forms (absl::Notification
// uses them): Lock, then Await. The timed forms return whether the
// condition held; the mutex is held on return either way.
void _ZN4absl7debian35Mutex8LockWhenERKNS0_9ConditionE(void* mu,
                                                       const void* cond) {
  Lock(mu);
  AwaitUntil(mu, cond, -1);
}

bool _ZN4absl7debian35Mutex19LockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE(
    void* mu, const void* cond, Duration timeout) {
  const double deadline =
      IsInfinite(timeout) ? -1 : NowSeconds() + Seconds(timeout);
  Lock(mu);
  return AwaitUntil(mu, cond, deadline);
}

bool _ZN4absl7debian35Mutex20LockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE(
    void* mu, const void* cond, Duration deadline) {
  Lock(mu);
  return AwaitUntil(mu, cond, IsInfinite(deadline) ? -1 : Seconds(deadline));
}

// CondVar::Wait(Mutex*): the mutex is released while waiting.
void _ZN4absl7debian37CondVar4WaitEPNS0_5MutexE(void* cv, void* mu) {
  __tsan_mutex_pre_unlock(mu, 0);
  __tsan_mutex_post_unlock(mu, 0);
  real__ZN4absl7debian37CondVar4WaitEPNS0_5MutexE()(cv, mu);
  __tsan_mutex_pre_lock(mu, 0);
  __tsan_mutex_post_lock(mu, 0, 0);
}

bool _ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE(
    void* cv, void* mu, Duration deadline) {
  __tsan_mutex_pre_unlock(mu, 0);
  __tsan_mutex_post_unlock(mu, 0);
  const bool timed_out =
      real__ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE()(
          cv, mu, deadline);
  __tsan_mutex_pre_lock(mu, 0);
  __tsan_mutex_post_lock(mu, 0, 0);
  return timed_out;
}

// CondVar::WaitWithTimeout(Mutex*, Duration): as a deadline. (absl's own
// WaitWithTimeout calls the exported WaitWithDeadline, which would be
// annotated a second time.)
bool _ZN4absl7debian37CondVar15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE(
    void* cv, void* mu, Duration timeout) {
  if (IsInfinite(timeout)) {
    _ZN4absl7debian37CondVar4WaitEPNS0_5MutexE(cv, mu);
    return false;
  }
  timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  int64_t hi = now.tv_sec + timeout.hi;
  uint64_t lo = static_cast<uint64_t>(now.tv_nsec) * 4 + timeout.lo;
  if (lo >= 4000000000u) {
    hi += 1;
    lo -= 4000000000u;
  }
  return _ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE(
      cv, mu, Duration{hi, static_cast<uint32_t>(lo)});
}

// -- gRPC: a batch's start happens before its completion --------------------

using StartBatchFn = grpc_call_error (*)(grpc_call*, const grpc_op*, size_t,
                                         void*, void*);
using RequestCallFn = grpc_call_error (*)(grpc_server*, grpc_call**,
                                          grpc_call_details*,
                                          grpc_metadata_array*,
                                          grpc_completion_queue*,
                                          grpc_completion_queue*, void*);
using RequestRegisteredCallFn = grpc_call_error (*)(
    grpc_server*, void*, grpc_call**, gpr_timespec*, grpc_metadata_array*,
    grpc_byte_buffer**, grpc_completion_queue*, grpc_completion_queue*, void*);
using NextFn = grpc_event (*)(grpc_completion_queue*, gpr_timespec, void*);
using PluckFn = grpc_event (*)(grpc_completion_queue*, void*, gpr_timespec,
                               void*);

static std::atomic<void*> slot_start_batch{nullptr};
static std::atomic<void*> slot_request_call{nullptr};
static std::atomic<void*> slot_request_registered_call{nullptr};
static std::atomic<void*> slot_cq_next{nullptr};
static std::atomic<void*> slot_cq_pluck{nullptr};

grpc_call_error grpc_call_start_batch(grpc_call* call, const grpc_op* ops,
                                      size_t nops, void* tag, void* reserved) {
  if (tag != nullptr) __tsan_release(tag);
  return Real<StartBatchFn>(&slot_start_batch, "grpc_call_start_batch")(
      call, ops, nops, tag, reserved);
}

grpc_call_error grpc_server_request_call(
    grpc_server* server, grpc_call** call, grpc_call_details* details,
    grpc_metadata_array* request_metadata,
    grpc_completion_queue* cq_bound_to_call,
    grpc_completion_queue* cq_for_notification, void* tag_new) {
  if (tag_new != nullptr) __tsan_release(tag_new);
  return Real<RequestCallFn>(&slot_request_call, "grpc_server_request_call")(
      server, call, details, request_metadata, cq_bound_to_call,
      cq_for_notification, tag_new);
}

grpc_call_error grpc_server_request_registered_call(
    grpc_server* server, void* registered_method, grpc_call** call,
    gpr_timespec* deadline, grpc_metadata_array* request_metadata,
    grpc_byte_buffer** optional_payload,
    grpc_completion_queue* cq_bound_to_call,
    grpc_completion_queue* cq_for_notification, void* tag_new) {
  if (tag_new != nullptr) __tsan_release(tag_new);
  return Real<RequestRegisteredCallFn>(&slot_request_registered_call,
                                       "grpc_server_request_registered_call")(
      server, registered_method, call, deadline, request_metadata,
      optional_payload, cq_bound_to_call, cq_for_notification, tag_new);
}

grpc_event grpc_completion_queue_next(grpc_completion_queue* cq,
                                      gpr_timespec deadline, void* reserved) {
  grpc_event ev = Real<NextFn>(&slot_cq_next, "grpc_completion_queue_next")(
      cq, deadline, reserved);
  if (ev.type == GRPC_OP_COMPLETE && ev.tag != nullptr) __tsan_acquire(ev.tag);
  return ev;
}

grpc_event grpc_completion_queue_pluck(grpc_completion_queue* cq, void* tag,
                                       gpr_timespec deadline, void* reserved) {
  grpc_event ev = Real<PluckFn>(&slot_cq_pluck, "grpc_completion_queue_pluck")(
      cq, tag, deadline, reserved);
  if (ev.type == GRPC_OP_COMPLETE && ev.tag != nullptr) __tsan_acquire(ev.tag);
  return ev;
}

}  // extern "C"
