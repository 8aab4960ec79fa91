/* Files named by a host (reference, learning memories): read only regular files of bounded size, replace
 * only regular files, atomically. The C twin of ilc_fmi/files/regular.py, with the same rules and messages.
 *
 * Every function that can fail returns 0 on success and -1 on failure, with a one-line reason in `msg`
 * (msg_size bytes) that does not name the file: the caller prefixes it with the path and what the file is.
 */
#ifndef CONTROLLER_FILES_H
#define CONTROLLER_FILES_H

#include <stddef.h>

#include "internal_names.h"

#define files_read_regular INTERNAL_NAME(files_read_regular)
#define files_write_atomically INTERNAL_NAME(files_write_atomically)

/* The bytes of `path` (links followed), which must be a regular file of at most max_bytes, opened
 * without blocking (a FIFO never blocks) and checked before reading. On success *data is malloc'ed
 * (free() it), NUL-terminated beyond *size. A missing file sets *not_found (if not NULL) to 1. */
int files_read_regular(const char *path, size_t max_bytes, char **data, size_t *size, int *not_found,
                       char *msg, size_t msg_size);

/* Write `size` bytes to a fresh temporary file beside path (O_EXCL, the umask's permissions), flush it
 * to disk and rename it over path; only an absent path or a regular file is replaced. A failure removes
 * the temporary file and leaves path as it was. */
int files_write_atomically(const char *path, const void *data, size_t size, char *msg, size_t msg_size);

#endif
