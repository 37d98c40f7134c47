/*
 * What the C test hosts (host.c, ../c_host_fmi3/host3.c) need of the platform they are compiled
 * for: load a shared library and resolve a function (dlopen/dlsym; LoadLibrary/GetProcAddress on
 * Windows), and the FMU's binaries/ folder and library suffix of that platform (FMI 2.0 and 3.0
 * names, as fmu/standalone/toolchain.py lays them out). So one host source is built for
 * x86-64 Linux (the system compiler), x86-64 Windows (run under wine) and aarch64 Linux (run
 * under qemu-user) by tests/platform_hosts.py.
 */
#ifdef _WIN32
#include <windows.h>
#define FMI2_PLATFORM "win64"
#define FMI3_PLATFORM "x86_64-windows"
#define FMU_SUFFIX ".dll"
#define strtok_r strtok_s
static void *lib_open(const char *path) { return (void *)LoadLibraryA(path); }
static void *lib_symbol(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static const char *lib_error(void) {
    static char text[64];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}
#else
#include <dlfcn.h>
#ifdef __APPLE__
#define FMU_SUFFIX ".dylib"
#else
#define FMU_SUFFIX ".so"
#endif
#if defined(__APPLE__) && defined(__aarch64__)
#define FMI2_PLATFORM "darwin64"
#define FMI3_PLATFORM "aarch64-darwin"
#elif defined(__APPLE__)
#define FMI2_PLATFORM "darwin64"
#define FMI3_PLATFORM "x86_64-darwin"
#elif defined(__aarch64__)
#define FMI2_PLATFORM "aarch64-linux"
#define FMI3_PLATFORM "aarch64-linux"
#else
#define FMI2_PLATFORM "linux64"
#define FMI3_PLATFORM "x86_64-linux"
#endif
static void *lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_symbol(void *lib, const char *name) { return dlsym(lib, name); }
static const char *lib_error(void) { return dlerror(); }
#endif
