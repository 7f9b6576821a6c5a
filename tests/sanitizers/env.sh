# Sourced (not run): the sanitizer run-time options for the trees built
# with -DSHRINKRL_SANITIZE=address|thread, with this folder's suppression
# files. Debian's gRPC, protobuf and abseil are not instrumented; the
# suppressions name only their frames, never ours.
#
#   . tests/sanitizers/env.sh && ctest --test-dir build-asan -L unit
_sanitizers_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:+$UBSAN_OPTIONS:}print_stacktrace=1:halt_on_error=1"
export TSAN_OPTIONS="${TSAN_OPTIONS:+$TSAN_OPTIONS:}suppressions=$_sanitizers_dir/tsan.supp:print_suppressions=0:second_deadlock_stack=1"
unset _sanitizers_dir
