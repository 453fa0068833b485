/* A registry of the live pointers an FMU handed out (instances, FMU states).

   Shared by the native layer (fmi2_shearer.c) and the pythonfmu shim
   (fmu_src/shim/fmi2_shim.c). A host may pass back a pointer it already freed
   (a second fmi2FreeInstance, a call after it) or one that was never ours: a
   function looks the pointer up here before it reads anything through it, so
   such a call is refused without touching freed memory. Instances may be made
   and freed on several threads, so the list is guarded by a spin lock (calls
   on one instance are never concurrent, FMI 2.0 says). A host may dlclose the
   library while instances live and load it again (ecos does): the library is
   linked -z nodelete (shearer_host.native.ELF_FLAGS), so the list survives. Portable C99 plus the
   compiler's atomic exchange (GCC, clang and zig: __sync; MSVC: Interlocked). */
#ifndef FMI2_REGISTRY_H
#define FMI2_REGISTRY_H

#include <stdint.h>
#include <stdlib.h>

#if defined(_MSC_VER)
#include <intrin.h>
#define REGISTRY_LOCK(r) while (_InterlockedExchange(&(r)->lock, 1L)) {}
#define REGISTRY_UNLOCK(r) _InterlockedExchange(&(r)->lock, 0L)
typedef long RegistryLock;
#else
#define REGISTRY_LOCK(r) while (__sync_lock_test_and_set(&(r)->lock, 1)) {}
#define REGISTRY_UNLOCK(r) __sync_lock_release(&(r)->lock)
typedef int RegistryLock;
#endif

typedef struct {
    const void **items;
    size_t n, capacity;
    volatile RegistryLock lock;
} Registry;

/* 1 if p is live (registered and not yet removed); p is never dereferenced. */
static int registry_has(Registry *r, const void *p)
{
    int found = 0;
    REGISTRY_LOCK(r);
    for (size_t i = 0; i < r->n && !found; i++) found = r->items[i] == p;
    REGISTRY_UNLOCK(r);
    return p != NULL && found;
}

/* Register p; 0 if out of memory (p is then not live). */
static int registry_add(Registry *r, const void *p)
{
    int ok = 1;
    REGISTRY_LOCK(r);
    if (r->n == r->capacity) {
        size_t capacity = r->capacity ? 2 * r->capacity : 16;
        const void **items = (const void **)realloc((void *)r->items, capacity * sizeof *items);
        if (items) {
            r->items = items;
            r->capacity = capacity;
        } else {
            ok = 0;
        }
    }
    if (ok) r->items[r->n++] = p;
    REGISTRY_UNLOCK(r);
    return ok;
}

/* Unregister p; 1 if it was live (exactly one caller wins a race to free it). */
static int registry_remove(Registry *r, const void *p)
{
    int found = 0;
    REGISTRY_LOCK(r);
    for (size_t i = 0; i < r->n; i++)
        if (r->items[i] == p) {
            r->items[i] = r->items[--r->n];
            found = 1;
            break;
        }
    if (r->n == 0) {   /* nothing live: nothing kept (a library unloaded now leaks nothing) */
        free((void *)r->items);
        r->items = NULL;
        r->capacity = 0;
    }
    REGISTRY_UNLOCK(r);
    return p != NULL && found;
}

/* Frees p, which registry_remove(p) just took out (so this call is the one that frees it), and
   its name (malloc'd, or NULL): its magic number cleared first, so that the memory, handed out
   again, never reads as a live one. */
static void free_unregistered(void *p, uint32_t *magic, char *name)
{
    *magic = 0;
    free(name);
    free(p);
}

#endif
