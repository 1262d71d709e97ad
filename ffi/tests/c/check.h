/* What the C tests share: their check (on failure, print the file, line and condition,
 * and return 1 from main) and the reading of the policy file they are given. */
#ifndef GLIDE_TEST_CHECK_H
#define GLIDE_TEST_CHECK_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define CHECK(cond)                                                                  \
    do {                                                                             \
        if (!(cond)) {                                                               \
            fprintf(stderr, "%s:%d: failed: %s\n", __FILE__, __LINE__, #cond);       \
            return 1;                                                                \
        }                                                                            \
    } while (0)

/* Reads the file at `path` into `buf` (`cap` bytes); its length, or 0 where it cannot be
 * read or does not fit. */
static size_t read_policy(const char *path, uint8_t *buf, size_t cap) {
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return 0;
    }
    size_t len = fread(buf, 1, cap, f);
    fclose(f);
    return len < cap ? len : 0;
}

#endif
