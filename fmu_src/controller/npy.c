/* The learning memory as a NumPy .npy file (see npy.h and ilc_fmi/fmu/controller/memory.py).
 *
 * Values are converted to and from little-endian bytes with shifts, so the file is the same on any host;
 * only the IEEE 754 binary64 format of double is assumed (checked below).
 */
#include "npy.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "files.h"

#if FLT_RADIX != 2 || DBL_MANT_DIG != 53 || DBL_MAX_EXP != 1024
#error "the learning memory needs IEEE 754 binary64 doubles"
#endif

#define NPY_MAX_HEADER_BYTES 4096 /* memory.MAX_HEADER_BYTES: numpy.save writes 128 bytes */
#define NPY_MAX_DIMENSIONS 64     /* numpy's limit */
#define NPY_ALIGN 64                 /* numpy.lib.format.ARRAY_ALIGN */
#define NPY_GROWTH_AXIS_MAX_DIGITS 21 /* numpy.lib.format.GROWTH_AXIS_MAX_DIGITS */
#define NPY_MAX_DIMENSION 0xffffffffffffffffull

/* Decimal digits of n into text (at least 24 bytes). */
static void format_unsigned(unsigned long long n, char *text)
{
    char reversed[24];
    size_t length = 0, i;
    do {
        reversed[length++] = (char)('0' + (int)(n % 10));
        n /= 10;
    } while (n > 0);
    for (i = 0; i < length; i++)
        text[i] = reversed[length - 1 - i];
    text[length] = '\0';
}

static void append(char *text, size_t text_size, const char *more)
{
    size_t length = strlen(text);
    if (length + 1 < text_size)
        snprintf(text + length, text_size - length, "%s", more);
}

/* ---- reading the header: a Python dict literal ---- */

typedef struct {
    const char *at, *end;
    char *reason; /* the parenthetical of "not a NumPy .npy learning memory (...)" */
    size_t reason_size;
} HeaderParser;

typedef struct {
    char descr[32];
    int has_descr, has_fortran_order, has_shape;
    int fortran_order;
    size_t dimensions;
    unsigned long long shape[NPY_MAX_DIMENSIONS];
} Header;

static int parse_error(HeaderParser *parser, const char *reason)
{
    snprintf(parser->reason, parser->reason_size, "%s", reason);
    return -1;
}

static void skip_space(HeaderParser *parser)
{
    while (parser->at < parser->end &&
           (*parser->at == ' ' || *parser->at == '\t' || *parser->at == '\n' || *parser->at == '\r'))
        parser->at++;
}

static int expect(HeaderParser *parser, char c, const char *reason)
{
    skip_space(parser);
    if (parser->at >= parser->end || *parser->at != c)
        return parse_error(parser, reason);
    parser->at++;
    return 0;
}

/* A quoted string without escapes into text (text_size bytes). */
static int parse_string(HeaderParser *parser, char *text, size_t text_size)
{
    char quote;
    size_t length = 0;
    skip_space(parser);
    if (parser->at >= parser->end || (*parser->at != '\'' && *parser->at != '"'))
        return parse_error(parser, "the header is not a dictionary of strings");
    quote = *parser->at++;
    while (parser->at < parser->end && *parser->at != quote) {
        if (*parser->at == '\\' || length + 1 >= text_size)
            return parse_error(parser, "unsupported string in the header");
        text[length++] = *parser->at++;
    }
    if (parser->at >= parser->end)
        return parse_error(parser, "unterminated string in the header");
    parser->at++;
    text[length] = '\0';
    return 0;
}

static int starts_with(HeaderParser *parser, const char *word)
{
    size_t length = strlen(word);
    if ((size_t)(parser->end - parser->at) < length || memcmp(parser->at, word, length) != 0)
        return 0;
    parser->at += length;
    return 1;
}

static int parse_bool(HeaderParser *parser, int *value)
{
    skip_space(parser);
    if (starts_with(parser, "True"))
        *value = 1;
    else if (starts_with(parser, "False"))
        *value = 0;
    else
        return parse_error(parser, "fortran_order is not a boolean");
    return 0;
}

/* A tuple of non-negative integers: "()", "(n,)", "(n, m)", "(n, m,)". */
static int parse_shape(HeaderParser *parser, Header *header)
{
    header->dimensions = 0;
    if (expect(parser, '(', "shape is not a tuple") != 0)
        return -1;
    for (;;) {
        unsigned long long value = 0;
        int digits = 0;
        skip_space(parser);
        if (header->dimensions == 0 && parser->at < parser->end && *parser->at == ')') {
            parser->at++; /* () */
            return 0;
        }
        if (header->dimensions == NPY_MAX_DIMENSIONS)
            break;
        while (parser->at < parser->end && *parser->at >= '0' && *parser->at <= '9') {
            unsigned digit = (unsigned)(*parser->at - '0');
            if (value > (NPY_MAX_DIMENSION - digit) / 10)
                return parse_error(parser, "shape has a dimension too large");
            value = value * 10 + digit;
            digits++;
            parser->at++;
        }
        if (digits == 0)
            break;
        header->shape[header->dimensions++] = value;
        skip_space(parser);
        if (parser->at < parser->end && *parser->at == ',') {
            parser->at++;
            skip_space(parser);
            if (parser->at < parser->end && *parser->at == ')') {
                parser->at++;
                return 0;
            }
            continue;
        }
        if (parser->at < parser->end && *parser->at == ')') {
            if (header->dimensions == 1) /* "(n)" is a number, not a tuple */
                break;
            parser->at++;
            return 0;
        }
        break;
    }
    return parse_error(parser, "shape is not a tuple of non-negative integers");
}

static int parse_header(HeaderParser *parser, Header *header)
{
    memset(header, 0, sizeof *header);
    if (expect(parser, '{', "the header is not a dictionary") != 0)
        return -1;
    for (;;) {
        char key[32];
        skip_space(parser);
        if (parser->at < parser->end && *parser->at == '}') {
            parser->at++;
            break;
        }
        if (parse_string(parser, key, sizeof key) != 0 || expect(parser, ':', "the header is not a dictionary") != 0)
            return -1;
        if (strcmp(key, "descr") == 0 && !header->has_descr) {
            header->has_descr = 1;
            skip_space(parser);
            if (parser->at < parser->end && (*parser->at == '[' || *parser->at == '('))
                return parse_error(parser, "descr is a structured type");
            if (parse_string(parser, header->descr, sizeof header->descr) != 0)
                return -1;
        } else if (strcmp(key, "fortran_order") == 0 && !header->has_fortran_order) {
            header->has_fortran_order = 1;
            if (parse_bool(parser, &header->fortran_order) != 0)
                return -1;
        } else if (strcmp(key, "shape") == 0 && !header->has_shape) {
            header->has_shape = 1;
            if (parse_shape(parser, header) != 0)
                return -1;
        } else {
            return parse_error(parser, "the header has other keys than descr, fortran_order and shape");
        }
        skip_space(parser);
        if (parser->at < parser->end && *parser->at == ',') {
            parser->at++;
            continue;
        }
        if (expect(parser, '}', "the header is not a dictionary") != 0)
            return -1;
        break;
    }
    skip_space(parser);
    if (parser->at != parser->end)
        return parse_error(parser, "text after the header's dictionary");
    if (!header->has_descr || !header->has_fortran_order || !header->has_shape)
        return parse_error(parser, "the header lacks descr, fortran_order or shape");
    return 0;
}

/* numpy's name of a dtype given by its descr, as str(dtype) prints it ("int32", ">f8", "<U5"). */
static void dtype_name(const char *descr, char *name, size_t name_size)
{
    static const struct {
        const char *code, *name;
    } names[] = {
        {"f2", "float16"}, {"f4", "float32"}, {"f8", "float64"}, {"f16", "float128"}, {"i1", "int8"},
        {"i2", "int16"},   {"i4", "int32"},   {"i8", "int64"},   {"u1", "uint8"},     {"u2", "uint16"},
        {"u4", "uint32"},  {"u8", "uint64"},  {"c8", "complex64"}, {"c16", "complex128"}, {"c32", "complex256"},
        {"b1", "bool"},    {"O", "object"},
    };
    size_t i;
    const char *code = descr;
    /* Native or no byte order: numpy names the type; big-endian types keep their code. */
    if (descr[0] == '<' || descr[0] == '|' || descr[0] == '=')
        code = descr + 1;
    if (code != descr || descr[0] == 'O')
        for (i = 0; i < sizeof names / sizeof names[0]; i++)
            /* float64 spelled other than '<f8' (numpy never writes it so) keeps its spelling */
            if (strcmp(code, names[i].code) == 0 && strcmp(code, "f8") != 0) {
                snprintf(name, name_size, "%s", names[i].name);
                return;
            }
    snprintf(name, name_size, "%s", descr);
}

static void format_shape(const Header *header, char *text, size_t text_size)
{
    size_t i;
    char number[24];
    snprintf(text, text_size, "(");
    for (i = 0; i < header->dimensions; i++) {
        if (i > 0)
            append(text, text_size, ", ");
        format_unsigned(header->shape[i], number);
        append(text, text_size, number);
    }
    append(text, text_size, header->dimensions == 1 ? ",)" : ")");
}

static double double_from_le(const unsigned char *bytes)
{
    uint64_t bits = 0;
    double value;
    int k;
    for (k = 7; k >= 0; k--)
        bits = (bits << 8) | bytes[k];
    memcpy(&value, &bits, sizeof value);
    return value;
}

static void double_to_le(double value, unsigned char *bytes)
{
    uint64_t bits;
    int k;
    memcpy(&bits, &value, sizeof bits);
    for (k = 0; k < 8; k++) {
        bytes[k] = (unsigned char)(bits & 0xffu);
        bits >>= 8;
    }
}

/* "nan", "inf" or "-inf", as numpy prints a float64. */
static const char *non_finite_text(double value)
{
    if (value != value)
        return "nan";
    return value > 0 ? "inf" : "-inf";
}

/* 0 when all n_rows x n_joints values are finite; else -1 with the first non-finite one (row-major) in msg. */
static int check_finite(const char *path, const char *prefix, const double *tau_ilc, size_t n_rows,
                        size_t n_joints, char *msg, size_t msg_size)
{
    size_t n, i;
    for (n = 0; n < n_rows; n++)
        for (i = 0; i < n_joints; i++) {
            double value = tau_ilc[n * n_joints + i];
            if (!isfinite(value)) {
                char sample[24], joint[24];
                format_unsigned((unsigned long long)n, sample);
                format_unsigned((unsigned long long)(i + 1), joint);
                snprintf(msg, msg_size, "%s: %snon-finite value %s at sample %s, joint %s", path, prefix,
                         non_finite_text(value), sample, joint);
                return -1;
            }
        }
    return 0;
}

int npy_read_memory(const char *path, size_t n_joints, size_t max_rows, double **tau_ilc, size_t *n_rows,
                    char *msg, size_t msg_size)
{
    char *data = NULL, reason[160], text[192], joints[24];
    size_t size = 0, max_bytes, header_length, data_start, rows, n, i, row_bytes = 8 * n_joints;
    int not_found = 0, major;
    const unsigned char *bytes;
    HeaderParser parser;
    Header header;
    double *values;

    *tau_ilc = NULL;
    *n_rows = 0;
    if (n_joints == 0 || n_joints > ((size_t)-1) / 8) { /* a caller's mistake */
        snprintf(msg, msg_size, "%s: cannot read the learning memory of %lu joints", path, (unsigned long)n_joints);
        return -1;
    }
    format_unsigned((unsigned long long)n_joints, joints);
    max_bytes = max_rows > ((size_t)-1 - NPY_MAX_HEADER_BYTES) / row_bytes
                    ? (size_t)-1 / 2
                    : NPY_MAX_HEADER_BYTES + row_bytes * max_rows;
    if (files_read_regular(path, max_bytes, &data, &size, &not_found, reason, sizeof reason) != 0) {
        if (not_found)
            snprintf(msg, msg_size, "%s: learning memory not found", path);
        else
            snprintf(msg, msg_size, "%s: cannot read the learning memory: %s", path, reason);
        return -1;
    }
    bytes = (const unsigned char *)data;
    /* magic "\x93NUMPY", major, minor, then the header length: 2 bytes (1.0) or 4 bytes (2.0, 3.0) */
    if (size < 10 || memcmp(data, "\x93NUMPY", 6) != 0) {
        snprintf(reason, sizeof reason, "no .npy magic string");
        goto not_npy;
    }
    major = bytes[6];
    if ((major != 1 && major != 2 && major != 3) || bytes[7] != 0) {
        char version[64];
        snprintf(version, sizeof version, "format version %d.%d is not supported", major, bytes[7]);
        snprintf(reason, sizeof reason, "%s", version);
        goto not_npy;
    }
    if (major == 1) {
        header_length = (size_t)bytes[8] | (size_t)bytes[9] << 8;
        data_start = 10;
    } else {
        if (size < 12) {
            snprintf(reason, sizeof reason, "the header is cut short");
            goto not_npy;
        }
        header_length = (size_t)bytes[8] | (size_t)bytes[9] << 8 | (size_t)bytes[10] << 16 | (size_t)bytes[11] << 24;
        data_start = 12;
    }
    if (header_length > size - data_start) {
        snprintf(reason, sizeof reason, "the header is cut short");
        goto not_npy;
    }
    parser.at = data + data_start;
    parser.end = data + data_start + header_length;
    parser.reason = reason;
    parser.reason_size = sizeof reason;
    if (memchr(parser.at, '\0', header_length) != NULL) {
        snprintf(reason, sizeof reason, "the header holds a NUL byte");
        goto not_npy;
    }
    if (parse_header(&parser, &header) != 0)
        goto not_npy;
    data_start += header_length;

    if (strcmp(header.descr, "<f8") != 0) {
        char name[48];
        dtype_name(header.descr, name, sizeof name);
        snprintf(msg, msg_size, "%s: learning memory must be float64, got %s", path, name);
        goto fail;
    }
    if (header.dimensions != 2) {
        format_shape(&header, text, sizeof text);
        snprintf(msg, msg_size, "%s: learning memory must be 2-D (N, %s), got shape %s", path, joints, text);
        goto fail;
    }
    if (header.shape[1] != (unsigned long long)n_joints) {
        format_unsigned(header.shape[1], text);
        snprintf(msg, msg_size, "%s: learning memory has %s joint columns, expected %s", path, text, joints);
        goto fail;
    }
    if (header.shape[0] == 0) {
        snprintf(msg, msg_size, "%s: learning memory has no samples", path);
        goto fail;
    }
    if (header.shape[0] > (unsigned long long)max_rows) {
        char allowed[24];
        format_unsigned(header.shape[0], text);
        format_unsigned((unsigned long long)max_rows, allowed);
        snprintf(msg, msg_size, "%s: learning memory has %s samples, more than the %s allowed", path, text, allowed);
        goto fail;
    }
    rows = (size_t)header.shape[0];
    /* Divided, not multiplied: rows may be as large as max_rows, and rows * row_bytes overflow. */
    if ((size - data_start) / row_bytes != rows || (size - data_start) % row_bytes != 0) {
        char actual[24], needed[24];
        format_unsigned((unsigned long long)(size - data_start), actual);
        if (header.shape[0] <= 0xffffffffffffffffull / row_bytes)
            format_unsigned(header.shape[0] * row_bytes, needed);
        else
            snprintf(needed, sizeof needed, "more");
        snprintf(reason, sizeof reason, "%s bytes of data, the shape needs %s", actual, needed);
        goto not_npy;
    }
    values = (double *)malloc(rows * row_bytes);
    if (values == NULL) {
        snprintf(msg, msg_size, "%s: cannot read the learning memory: out of memory", path);
        goto fail;
    }
    bytes += data_start;
    for (n = 0; n < rows; n++)
        for (i = 0; i < n_joints; i++) {
            /* Fortran order stores column after column: transpose into row-major. */
            size_t stored = header.fortran_order ? i * rows + n : n * n_joints + i;
            values[n * n_joints + i] = double_from_le(bytes + 8 * stored);
        }
    free(data);
    if (check_finite(path, "", values, rows, n_joints, msg, msg_size) != 0) {
        free(values);
        return -1;
    }
    *tau_ilc = values;
    *n_rows = rows;
    return 0;

not_npy:
    snprintf(msg, msg_size, "%s: not a NumPy .npy learning memory (%s)", path, reason);
fail:
    free(data);
    return -1;
}

int npy_write_memory(const char *path, const double *tau_ilc, size_t n_rows, size_t n_joints, char *msg,
                     size_t msg_size)
{
    char header[160], rows_text[24], joints[24], reason[160];
    size_t header_length, padding, total, prefix, n, i, row_bytes = 8 * n_joints;
    unsigned char *file;
    int result;

    if (n_joints == 0 || n_joints > ((size_t)-1) / 8) { /* a caller's mistake */
        snprintf(msg, msg_size, "%s: cannot write the learning memory of %lu joints", path, (unsigned long)n_joints);
        return -1;
    }
    if (check_finite(path, "not written: ", tau_ilc, n_rows, n_joints, msg, msg_size) != 0)
        return -1;
    if (n_rows > ((size_t)-1 - 256) / row_bytes) {
        snprintf(msg, msg_size, "%s: cannot write the learning memory: too many samples", path);
        return -1;
    }
    /* As numpy.lib.format writes it: the dict with sorted keys, spaces so that the first axis can grow
     * to 21 digits in place, then spaces and a newline up to a multiple of 64 bytes (at least one space). */
    format_unsigned((unsigned long long)n_rows, rows_text);
    format_unsigned((unsigned long long)n_joints, joints);
    snprintf(header, sizeof header, "{'descr': '<f8', 'fortran_order': False, 'shape': (%s, %s), }", rows_text,
             joints);
    for (i = strlen(rows_text); i < NPY_GROWTH_AXIS_MAX_DIGITS; i++)
        append(header, sizeof header, " ");
    header_length = strlen(header);
    prefix = 10; /* magic, version 1.0, 2-byte header length */
    padding = NPY_ALIGN - (prefix + header_length + 1) % NPY_ALIGN;
    total = prefix + header_length + padding + 1;
    file = (unsigned char *)malloc(total + n_rows * row_bytes);
    if (file == NULL) {
        snprintf(msg, msg_size, "%s: cannot write the learning memory: out of memory", path);
        return -1;
    }
    memcpy(file, "\x93NUMPY\x01\x00", 8);
    file[8] = (unsigned char)((total - prefix) & 0xffu);
    file[9] = (unsigned char)((total - prefix) >> 8);
    memcpy(file + prefix, header, header_length);
    memset(file + prefix + header_length, ' ', padding);
    file[total - 1] = '\n';
    for (n = 0; n < n_rows; n++)
        for (i = 0; i < n_joints; i++)
            double_to_le(tau_ilc[n * n_joints + i], file + total + 8 * (n * n_joints + i));
    result = files_write_atomically(path, file, total + n_rows * row_bytes, reason, sizeof reason);
    free(file);
    if (result != 0) {
        snprintf(msg, msg_size, "%s: cannot write the learning memory: %s", path, reason);
        return -1;
    }
    return 0;
}
