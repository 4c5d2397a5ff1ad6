/* LD_PRELOAD shim for the atomic-write tests (test/test_reliability_nodes.py): makes a process
 * die in the middle of writing a file, the way a power cut or a kill would.
 *
 *   TC_CRASH_FILE=calibration.yaml  base name of the result file to crash on
 *   TC_CRASH_AT=write   the first write() to a temporary file of it ("<name>.tmp-...") writes half
 *                       of its bytes, then the process exits at once (_exit(86), no clean-up)
 *   TC_CRASH_AT=rename  the process exits just before the temporary file is renamed onto <name>
 *
 * Built by the test with `cc -shared -fPIC -o crash_on_write.so crash_on_write.c -ldl`.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

static int crash_fd = -1;

static const char* base_name(const char* path) {
  const char* s = strrchr(path, '/');
  return s ? s + 1 : path;
}

/* 1 when path is "<dir>/<TC_CRASH_FILE><suffix...>" with suffix starting ".tmp-" (temp) or "" (final). */
static int matches(const char* path, int temporary) {
  const char* want = getenv("TC_CRASH_FILE");
  if (!want || !path) return 0;
  const char* b = base_name(path);
  size_t n = strlen(want);
  if (strncmp(b, want, n) != 0) return 0;
  return temporary ? strncmp(b + n, ".tmp-", 5) == 0 : b[n] == '\0';
}

static int mode_is(const char* m) {
  const char* at = getenv("TC_CRASH_AT");
  return at && strcmp(at, m) == 0;
}

static int track(int fd, const char* path) {
  if (fd >= 0 && mode_is("write") && matches(path, 1)) crash_fd = fd;
  return fd;
}

int open(const char* path, int flags, ...) {
  static int (*real)(const char*, int, ...) = NULL;
  if (!real) real = (int (*)(const char*, int, ...))dlsym(RTLD_NEXT, "open");
  mode_t mode = 0;
  if (flags & O_CREAT) {
    va_list ap;
    va_start(ap, flags);
    mode = va_arg(ap, mode_t);
    va_end(ap);
  }
  return track(real(path, flags, mode), path);
}

int open64(const char* path, int flags, ...) {
  static int (*real)(const char*, int, ...) = NULL;
  if (!real) real = (int (*)(const char*, int, ...))dlsym(RTLD_NEXT, "open64");
  mode_t mode = 0;
  if (flags & O_CREAT) {
    va_list ap;
    va_start(ap, flags);
    mode = va_arg(ap, mode_t);
    va_end(ap);
  }
  return track(real(path, flags, mode), path);
}

ssize_t write(int fd, const void* buf, size_t count) {
  static ssize_t (*real)(int, const void*, size_t) = NULL;
  if (!real) real = (ssize_t (*)(int, const void*, size_t))dlsym(RTLD_NEXT, "write");
  if (fd >= 0 && fd == crash_fd && count > 1) {
    real(fd, buf, count / 2);
    static const char msg[] = "crash_on_write: process killed in the middle of writing\n";
    real(2, msg, sizeof(msg) - 1);
    _exit(86);
  }
  return real(fd, buf, count);
}

int rename(const char* from, const char* to) {
  static int (*real)(const char*, const char*) = NULL;
  if (!real) real = (int (*)(const char*, const char*))dlsym(RTLD_NEXT, "rename");
  if (mode_is("rename") && matches(from, 1) && matches(to, 0)) {
    static const char msg[] = "crash_on_write: process killed before the rename onto the result\n";
    ssize_t ignored = write(2, msg, sizeof(msg) - 1);
    (void)ignored;
    _exit(86);
  }
  return real(from, to);
}
