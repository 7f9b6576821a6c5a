// Happens-before that gRPC core establishes and ThreadSanitizer cannot see.
//
// A callback reactor's StartRead, StartWrite and Finish happen before the
// callbacks gRPC then runs on its own threads, OnDone (which deletes the
// reactor) included. gRPC core orders them, but Debian's gRPC is not built
// with TSan, so a TSan build sees the delete race with the calls. In a TSan
// build (-DSHRINKRL_SANITIZE=thread) these two say so; elsewhere they are
// nothing. HandOver(this) just before each Start* and Finish and at the end
// of OnCancel (which runs before OnDone), TakeBack(this) first thing in
// OnReadDone, OnWriteDone and OnDone. Thread-safe.
#ifndef SHRINKRL_COMMON_RPC_TSAN_H_
#define SHRINKRL_COMMON_RPC_TSAN_H_

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SHRINKRL_TSAN 1
#endif
#endif

#ifdef SHRINKRL_TSAN
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
#endif

namespace shrinkrl::rpc {

#ifdef SHRINKRL_TSAN
inline void HandOver(void* reactor) { __tsan_release(reactor); }
inline void TakeBack(void* reactor) { __tsan_acquire(reactor); }
#else
inline void HandOver(void*) {}
inline void TakeBack(void*) {}
#endif

}  // namespace shrinkrl::rpc

#endif  // SHRINKRL_COMMON_RPC_TSAN_H_
