/* The C tests' one check: on failure, print the file, line and condition, and return 1
 * from main. */
#ifndef GLIDE_TEST_CHECK_H
#define GLIDE_TEST_CHECK_H

#include <stdio.h>

#define CHECK(cond)                                                                  \
    do {                                                                             \
        if (!(cond)) {                                                               \
            fprintf(stderr, "%s:%d: failed: %s\n", __FILE__, __LINE__, #cond);       \
            return 1;                                                                \
        }                                                                            \
    } while (0)

#endif
