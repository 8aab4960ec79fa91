/* The learning memory: tau_ilc of one trial in a NumPy .npy file (format of ilc_fmi/fmu/controller/memory.py):
 * float64, shape (N, n) for n joints, C order (Fortran order is read too), little-endian. Messages are
 * memory.py's. The number of joints is an argument, as the Q-filter's and the resampling's columns are.
 */
#ifndef CONTROLLER_NPY_H
#define CONTROLLER_NPY_H

#include <stddef.h>

#include "internal_names.h"

#define npy_read_memory INTERNAL_NAME(npy_read_memory)
#define npy_write_memory INTERNAL_NAME(npy_write_memory)

/* Read tau_ilc of n_joints >= 1 columns and any number of rows >= 1 (the file's header says how many; at
 * most max_rows), checked as memory.read_memory checks it: header, dtype, shape, size, every value finite.
 * On success *tau_ilc is a malloc'ed array of *n_rows x n_joints doubles, row-major. On failure `msg` holds
 * the whole line, path first ("<path>: learning memory not found"). Returns 0 or -1. */
int npy_read_memory(const char *path, size_t n_joints, size_t max_rows, double **tau_ilc, size_t *n_rows,
                    char *msg, size_t msg_size);

/* Write tau_ilc (n_rows x n_joints, row-major, n_joints >= 1) atomically as a version 1.0 .npy file
 * byte-identical to numpy.save's; a non-finite value is refused before anything is written. Returns 0 or -1
 * with the whole line in msg. */
int npy_write_memory(const char *path, const double *tau_ilc, size_t n_rows, size_t n_joints, char *msg,
                     size_t msg_size);

#endif
