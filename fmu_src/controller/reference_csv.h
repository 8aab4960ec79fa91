/* The reference trajectory file (format of ilc_fmi/reference_file.py): one header line
 * `time,q_d[1],...,q_d[7],qd_d[1],...,qd_d[7],qdd_d[1],...,qdd_d[7]`, then one row of 22 numbers per
 * sample, equally spaced from time 0. Numbers are parsed independently of the host's locale.
 */
#ifndef CONTROLLER_REFERENCE_CSV_H
#define CONTROLLER_REFERENCE_CSV_H

#include <stddef.h>

#include "internal_names.h"

#define REFERENCE_JOINTS 7
#define REFERENCE_COLUMNS 22
#define REFERENCE_MAX_BYTES ((size_t)256 << 20)
#define reference_read INTERNAL_NAME(reference_read)
#define reference_read_bytes INTERNAL_NAME(reference_read_bytes)
#define reference_free INTERNAL_NAME(reference_free)

typedef struct {
    size_t n;      /* samples, >= 2 */
    double dt;     /* time[1] - time[0] */
    double *time;  /* n */
    double *q_d;   /* n x 7, row-major */
    double *qd_d;  /* n x 7 */
    double *qdd_d; /* n x 7 */
} Reference;

/* Read and check the file as reference_file.read_reference does (header, >= 2 rows of 22 values, all
 * finite, time from 0 equally spaced). Returns 0, or -1 with the whole line in msg (path first). */
int reference_read(const char *path, Reference *ref, char *msg, size_t msg_size);

/* reference_read, and on success the file's bytes that were parsed (malloc'ed, free() them) in *bytes,
 * *bytes_size: what a later read can be compared with. */
int reference_read_bytes(const char *path, Reference *ref, char **bytes, size_t *bytes_size, char *msg,
                         size_t msg_size);

/* Release what reference_read allocated; safe on a zeroed Reference and twice. */
void reference_free(Reference *ref);

#endif
