/* The learning memory: tau_ilc of one trial in a NumPy .npy file (format of ilc_fmi/controller/memory.py):
 * float64, shape (N, 7), C order (Fortran order is read too), little-endian. Messages are memory.py's.
 */
#ifndef CONTROLLER_NPY_H
#define CONTROLLER_NPY_H

#include <stddef.h>

#include "internal_names.h"

#define NPY_JOINTS 7
#define npy_read_memory INTERNAL_NAME(npy_read_memory)
#define npy_write_memory INTERNAL_NAME(npy_write_memory)

/* Read tau_ilc of any number of rows >= 1 (the file's header says how many; at most max_rows), checked
 * as memory.read_memory checks it: header, dtype, shape, size, every value finite. On success
 * *tau_ilc is a malloc'ed array of *n_rows x 7 doubles, row-major. On failure `msg` holds the whole
 * line, path first ("<path>: learning memory not found"). Returns 0 or -1. */
int npy_read_memory(const char *path, size_t max_rows, double **tau_ilc, size_t *n_rows, char *msg,
                    size_t msg_size);

/* Write tau_ilc (n_rows x 7, row-major) atomically as a version 1.0 .npy file byte-identical to
 * numpy.save's; a non-finite value is refused before anything is written. Returns 0 or -1 with the
 * whole line in msg. */
int npy_write_memory(const char *path, const double *tau_ilc, size_t n_rows, char *msg, size_t msg_size);

#endif
