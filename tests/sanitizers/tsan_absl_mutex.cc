// Teaches ThreadSanitizer about absl::Mutex and absl::CondVar. Linked into
// every executable of a -DSHRINKRL_SANITIZE=thread tree, never elsewhere.
//
// Debian's abseil is not built with TSan, so its mutex locks and unlocks
// with atomics and futexes TSan cannot see, and every pair of threads that
// take turns under one absl::Mutex looks like a data race. An abseil built
// with TSan annotates each lock and unlock (ABSL_TSAN_MUTEX_*); here the
// executable defines the same public functions, which the dynamic linker
// then prefers for every caller (our code, gRPC's, abseil's own calls through
// its PLT), tells TSan what each one does, and calls the library's own
// function, found with dlsym(RTLD_NEXT). Only happens-before is annotated:
// the locking itself is abseil's, unchanged.
//
// Every public entry point that takes, gives back or waits on a mutex is
// here; one left out would leave TSan with a lock it saw taken and never
// given back (or the reverse). Reader locks are annotated as read locks;
// waits (Await, CondVar::Wait) as an unlock before and a lock after.
// Destruction is not annotated: the mutexes inside gRPC's objects are
// destroyed by whichever thread drops the last reference, an order TSan
// cannot see, and TSan forgets a heap mutex when its memory is freed. The
// mangled names are abseil 20220623's as Debian 12 builds it (inline
// namespace debian3); a name that is not found aborts at the first call.
//
// Threading: the functions are called from any thread; each resolves its
// real function once, in a function-local static; Scope's depth is per
// thread.
#include <dlfcn.h>
#include <sanitizer/tsan_interface.h>

#include <cstdio>
#include <cstdlib>

#include "absl/synchronization/mutex.h"

namespace {

template <typename Fn>
Fn Real(const char* mangled) {
  void* f = dlsym(RTLD_NEXT, mangled);
  if (f == nullptr) {
    std::fprintf(stderr,
                 "tsan_absl_mutex: %s is not in the loaded abseil; the shim "
                 "(tests/sanitizers/tsan_absl_mutex.cc) names Debian 12's "
                 "abseil 20220623\n",
                 mangled);
    std::abort();
  }
  return reinterpret_cast<Fn>(f);
}

constexpr unsigned kWrite = 0;
constexpr unsigned kRead = __tsan_mutex_read_lock;
constexpr unsigned kTry = __tsan_mutex_try_lock;

// Shim calls of this thread under way. Abseil's functions call each other
// through the PLT too (CondVar::WaitWithTimeout calls WaitWithDeadline),
// which lands in this file again: only the outermost call annotates.
thread_local int t_depth = 0;

// What one shim call tells TSan.
class Scope {
 public:
  Scope() : outermost_(t_depth++ == 0) {}
  ~Scope() { --t_depth; }
  Scope(const Scope&) = delete;
  Scope& operator=(const Scope&) = delete;

  void BeforeLock(void* mu, unsigned mode) const {
    if (outermost_) __tsan_mutex_pre_lock(mu, mode);
  }
  // `held`: whether the lock was taken (a try may fail).
  void AfterLock(void* mu, unsigned mode, bool held = true) const {
    if (outermost_) {
      __tsan_mutex_post_lock(
          mu, held ? mode : mode | __tsan_mutex_try_lock_failed, 0);
    }
  }
  void BeforeUnlock(void* mu, unsigned mode) const {
    if (outermost_) __tsan_mutex_pre_unlock(mu, mode);
  }
  void AfterUnlock(void* mu, unsigned mode) const {
    if (outermost_) __tsan_mutex_post_unlock(mu, mode);
  }
  // A wait: the mutex is given back before it and held again after it.
  void BeforeWait(void* mu) const {
    BeforeUnlock(mu, kWrite);
    AfterUnlock(mu, kWrite);
  }
  void AfterWait(void* mu) const {
    BeforeLock(mu, kWrite);
    AfterLock(mu, kWrite);
  }

 private:
  const bool outermost_;
};

}  // namespace

namespace absl {
ABSL_NAMESPACE_BEGIN

void Mutex::Lock() {
  static const auto real =
      Real<void (*)(Mutex*)>("_ZN4absl7debian35Mutex4LockEv");
  const Scope scope;
  scope.BeforeLock(this, kWrite);
  real(this);
  scope.AfterLock(this, kWrite);
}

void Mutex::ReaderLock() {
  static const auto real =
      Real<void (*)(Mutex*)>("_ZN4absl7debian35Mutex10ReaderLockEv");
  const Scope scope;
  scope.BeforeLock(this, kRead);
  real(this);
  scope.AfterLock(this, kRead);
}

bool Mutex::TryLock() {
  static const auto real =
      Real<bool (*)(Mutex*)>("_ZN4absl7debian35Mutex7TryLockEv");
  const Scope scope;
  scope.BeforeLock(this, kWrite | kTry);
  const bool held = real(this);
  scope.AfterLock(this, kWrite | kTry, held);
  return held;
}

bool Mutex::ReaderTryLock() {
  static const auto real =
      Real<bool (*)(Mutex*)>("_ZN4absl7debian35Mutex13ReaderTryLockEv");
  const Scope scope;
  scope.BeforeLock(this, kRead | kTry);
  const bool held = real(this);
  scope.AfterLock(this, kRead | kTry, held);
  return held;
}

void Mutex::Unlock() {
  static const auto real =
      Real<void (*)(Mutex*)>("_ZN4absl7debian35Mutex6UnlockEv");
  const Scope scope;
  scope.BeforeUnlock(this, kWrite);
  real(this);
  scope.AfterUnlock(this, kWrite);
}

void Mutex::ReaderUnlock() {
  static const auto real =
      Real<void (*)(Mutex*)>("_ZN4absl7debian35Mutex12ReaderUnlockEv");
  const Scope scope;
  scope.BeforeUnlock(this, kRead);
  real(this);
  scope.AfterUnlock(this, kRead);
}

// Out of line in abseil, and its own call to Unlock need not go through
// the PLT.
void ReleasableMutexLock::Release() {
  static const auto real = Real<void (*)(ReleasableMutexLock*)>(
      "_ZN4absl7debian319ReleasableMutexLock7ReleaseEv");
  Mutex* const mu = this->mu_;
  const Scope scope;
  scope.BeforeUnlock(mu, kWrite);
  real(this);
  scope.AfterUnlock(mu, kWrite);
}

// The conditional locks hold the mutex on return whatever they return.
void Mutex::LockWhen(const Condition& cond) {
  static const auto real = Real<void (*)(Mutex*, const Condition&)>(
      "_ZN4absl7debian35Mutex8LockWhenERKNS0_9ConditionE");
  const Scope scope;
  scope.BeforeLock(this, kWrite);
  real(this, cond);
  scope.AfterLock(this, kWrite);
}

void Mutex::ReaderLockWhen(const Condition& cond) {
  static const auto real = Real<void (*)(Mutex*, const Condition&)>(
      "_ZN4absl7debian35Mutex14ReaderLockWhenERKNS0_9ConditionE");
  const Scope scope;
  scope.BeforeLock(this, kRead);
  real(this, cond);
  scope.AfterLock(this, kRead);
}

bool Mutex::LockWhenWithTimeout(const Condition& cond, Duration timeout) {
  static const auto real = Real<bool (*)(Mutex*, const Condition&, Duration)>(
      "_ZN4absl7debian35Mutex19LockWhenWithTimeoutERKNS0_9ConditionENS0_"
      "8DurationE");
  const Scope scope;
  scope.BeforeLock(this, kWrite);
  const bool met = real(this, cond, timeout);
  scope.AfterLock(this, kWrite);
  return met;
}

bool Mutex::ReaderLockWhenWithTimeout(const Condition& cond, Duration timeout) {
  static const auto real = Real<bool (*)(Mutex*, const Condition&, Duration)>(
      "_ZN4absl7debian35Mutex25ReaderLockWhenWithTimeoutERKNS0_9ConditionENS0_"
      "8DurationE");
  const Scope scope;
  scope.BeforeLock(this, kRead);
  const bool met = real(this, cond, timeout);
  scope.AfterLock(this, kRead);
  return met;
}

bool Mutex::LockWhenWithDeadline(const Condition& cond, Time deadline) {
  static const auto real = Real<bool (*)(Mutex*, const Condition&, Time)>(
      "_ZN4absl7debian35Mutex20LockWhenWithDeadlineERKNS0_9ConditionENS0_"
      "4TimeE");
  const Scope scope;
  scope.BeforeLock(this, kWrite);
  const bool met = real(this, cond, deadline);
  scope.AfterLock(this, kWrite);
  return met;
}

bool Mutex::ReaderLockWhenWithDeadline(const Condition& cond, Time deadline) {
  static const auto real = Real<bool (*)(Mutex*, const Condition&, Time)>(
      "_ZN4absl7debian35Mutex26ReaderLockWhenWithDeadlineERKNS0_9ConditionENS0_"
      "4TimeE");
  const Scope scope;
  scope.BeforeLock(this, kRead);
  const bool met = real(this, cond, deadline);
  scope.AfterLock(this, kRead);
  return met;
}

// A wait gives the mutex back and takes it again before it returns.
void Mutex::Await(const Condition& cond) {
  static const auto real = Real<void (*)(Mutex*, const Condition&)>(
      "_ZN4absl7debian35Mutex5AwaitERKNS0_9ConditionE");
  const Scope scope;
  scope.BeforeWait(this);
  real(this, cond);
  scope.AfterWait(this);
}

bool Mutex::AwaitWithTimeout(const Condition& cond, Duration timeout) {
  static const auto real = Real<bool (*)(Mutex*, const Condition&, Duration)>(
      "_ZN4absl7debian35Mutex16AwaitWithTimeoutERKNS0_9ConditionENS0_"
      "8DurationE");
  const Scope scope;
  scope.BeforeWait(this);
  const bool met = real(this, cond, timeout);
  scope.AfterWait(this);
  return met;
}

bool Mutex::AwaitWithDeadline(const Condition& cond, Time deadline) {
  static const auto real = Real<bool (*)(Mutex*, const Condition&, Time)>(
      "_ZN4absl7debian35Mutex17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE");
  const Scope scope;
  scope.BeforeWait(this);
  const bool met = real(this, cond, deadline);
  scope.AfterWait(this);
  return met;
}

void CondVar::Wait(Mutex* mu) {
  static const auto real = Real<void (*)(CondVar*, Mutex*)>(
      "_ZN4absl7debian37CondVar4WaitEPNS0_5MutexE");
  const Scope scope;
  scope.BeforeWait(mu);
  real(this, mu);
  scope.AfterWait(mu);
}

bool CondVar::WaitWithTimeout(Mutex* mu, Duration timeout) {
  static const auto real = Real<bool (*)(CondVar*, Mutex*, Duration)>(
      "_ZN4absl7debian37CondVar15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE");
  const Scope scope;
  scope.BeforeWait(mu);
  const bool timed_out = real(this, mu, timeout);
  scope.AfterWait(mu);
  return timed_out;
}

bool CondVar::WaitWithDeadline(Mutex* mu, Time deadline) {
  static const auto real = Real<bool (*)(CondVar*, Mutex*, Time)>(
      "_ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE");
  const Scope scope;
  scope.BeforeWait(mu);
  const bool timed_out = real(this, mu, deadline);
  scope.AfterWait(mu);
  return timed_out;
}

ABSL_NAMESPACE_END
}  // namespace absl
