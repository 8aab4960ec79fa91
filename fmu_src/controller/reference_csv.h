/* The reference trajectory file (format of ilc_fmi/task/reference_file.py): one header line
 * `time,q_d[1],...,q_d[n],qd_d[1],...,qd_d[n],qdd_d[1],...,qdd_d[n]` for n joints, then one row of 1 + 3 n
 * numbers per sample, equally spaced from time 0. Numbers are parsed independently of the host's locale.
 * The number of joints expected is an argument, as the Q-filter's and the resampling's columns are.
 */
#ifndef CONTROLLER_REFERENCE_CSV_H
#define CONTROLLER_REFERENCE_CSV_H

#include <stddef.h>

#include "internal_names.h"

#define REFERENCE_MAX_BYTES ((size_t)256 << 20)
#define reference_read INTERNAL_NAME(reference_read)
#define reference_read_bytes INTERNAL_NAME(reference_read_bytes)
#define reference_free INTERNAL_NAME(reference_free)

typedef struct {
    size_t n;      /* samples, >= 2 */
    double dt;     /* time[1] - time[0] */
    double *time;  /* n */
    double *q_d;   /* n x joints, row-major */
    double *qd_d;  /* n x joints */
    double *qdd_d; /* n x joints */
} Reference;

/* Read and check the file as reference_file.read_reference(path, n_joints) does (the header of n_joints >= 1
 * joints, >= 2 rows of 1 + 3 n_joints values, all finite, time from 0 equally spaced). Returns 0, or -1 with
 * the whole line in msg (path first). */
int reference_read(const char *path, size_t n_joints, Reference *ref, char *msg, size_t msg_size);

/* reference_read, and on success the file's bytes that were parsed (malloc'ed, free() them) in *bytes,
 * *bytes_size: what a later read can be compared with. */
int reference_read_bytes(const char *path, size_t n_joints, Reference *ref, char **bytes, size_t *bytes_size,
                         char *msg, size_t msg_size);

/* Release what reference_read allocated; safe on a zeroed Reference and twice. */
void reference_free(Reference *ref);

#endif
