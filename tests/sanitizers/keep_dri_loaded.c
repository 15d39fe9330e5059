/* LD_PRELOAD helper of tests/sanitize.sh (docs/sanitizers.md, "Mesa's DRI driver").
 * Mesa unloads its software DRI driver (dri/swrast_dri.so) with dlclose() when VTK closes
 * the X display, and leaves a few allocations of its own behind. By the time LeakSanitizer
 * looks at them the driver is unmapped, so its report names "<unknown module>" and no
 * suppression can match the library. This dlclose() keeps Mesa's DRI drivers mapped (the
 * process is about to exit anyway) so that lsan.supp can name swrast_dri.so; every other
 * handle goes to the real dlclose(). Open MPI does the same with its MCA components
 * (.../openmpi/lib/openmpi3/mca_*.so, unloaded in MPI_Finalize): they are kept mapped too,
 * so that its leaks at finalize name their library (tests/parallel). Nothing else changes. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <link.h>
#include <stddef.h>
#include <string.h>

#pragma GCC diagnostic ignored "-Wnonnull-compare" /* glibc declares handle nonnull */
int dlclose(void* handle) {
  static int (*real_dlclose)(void*) = NULL;
  struct link_map* map = NULL;
  if (handle != NULL && dlinfo(handle, RTLD_DI_LINKMAP, &map) == 0 && map != NULL &&
      map->l_name != NULL &&
      ((strstr(map->l_name, "/dri/") != NULL && strstr(map->l_name, "_dri.so") != NULL) ||
       strstr(map->l_name, "/openmpi/") != NULL))
    return 0;
  if (real_dlclose == NULL) real_dlclose = (int (*)(void*))dlsym(RTLD_NEXT, "dlclose");
  return real_dlclose(handle);
}
