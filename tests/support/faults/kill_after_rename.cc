// A fault for end-to-end tests, loaded with LD_PRELOAD: the first process
// that renames a file onto a path ending in $SHRINKRL_FAULT_RENAMED_ONTO
// kills itself with SIGKILL right after that rename — a process killed
// between writing a file and answering for it. Once per run: the process
// that fires creates $SHRINKRL_FAULT_MARK (exclusively), and none fires
// while that file exists.
#include <dlfcn.h>
#include <fcntl.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <string_view>

extern "C" int rename(const char* from, const char* to) {
  using Rename = int (*)(const char*, const char*);
  static const auto real = reinterpret_cast<Rename>(dlsym(RTLD_NEXT, "rename"));
  const int result = real(from, to);
  const char* onto = std::getenv("SHRINKRL_FAULT_RENAMED_ONTO");
  const char* mark = std::getenv("SHRINKRL_FAULT_MARK");
  if (result == 0 && onto != nullptr && mark != nullptr &&
      std::string_view(to).ends_with(onto) &&
      open(mark, O_CREAT | O_EXCL | O_WRONLY, 0644) >= 0) {
    raise(SIGKILL);
  }
  return result;
}
