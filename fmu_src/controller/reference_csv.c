/* The reference CSV, read as ilc_fmi/task/reference_file.py reads it with numpy.loadtxt (see reference_csv.h).
 *
 * Numbers are parsed by strtod in a "C" locale object made for the call (strtod_l), so the host's
 * LC_NUMERIC (a comma-decimal locale, say) cannot change them; a correctly rounded strtod gives the
 * same doubles as numpy. Fields are checked against the grammar numpy accepts first (no hex floats, no
 * "nan(...)"), and numpy's messages are repeated where it would refuse the file.
 */
#if (defined(__linux__) || defined(__CYGWIN__)) && !defined(_GNU_SOURCE) /* g++ defines it itself */
#define _GNU_SOURCE /* glibc declares newlocale and strtod_l only then */
#endif

#include "reference_csv.h"

#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__APPLE__)
#include <xlocale.h>
#endif

#include "files.h"

#ifdef _WIN32
typedef _locale_t NumberLocale;
#define number_locale_new() _create_locale(LC_NUMERIC, "C")
#define number_locale_free(locale) _free_locale(locale)
#define number_parse(text, end, locale) _strtod_l(text, end, locale)
#else
typedef locale_t NumberLocale;
#define number_locale_new() newlocale(LC_NUMERIC_MASK, "C", (locale_t)0)
#define number_locale_free(locale) freelocale(locale)
#define number_parse(text, end, locale) strtod_l(text, end, locale)
#endif

/* Python's str.isspace for ASCII: what str.strip() and numpy strip around a field. */
static int is_space(char c)
{
    return c == ' ' || (c >= '\t' && c <= '\r') || (c >= '\x1c' && c <= '\x1f');
}

/* 1 when [at, end) starts with `text`, which is then skipped. */
static int skip_text(const char **at, const char *end, const char *text)
{
    size_t length = strlen(text);
    if ((size_t)(end - *at) < length || memcmp(*at, text, length) != 0)
        return 0;
    *at += length;
    return 1;
}

/* The number of joints n >= 1 of a header line [at, end) (without its surrounding whitespace) that is exactly
 * `time,q_d[1],...,q_d[n],qd_d[1],...,qd_d[n],qdd_d[1],...,qdd_d[n]`; 0 for any other line. */
static size_t header_joints(const char *at, const char *end)
{
    static const char *const signals[3] = {"q_d", "qd_d", "qdd_d"};
    size_t fields = 1, n, i;
    const char *p;
    int s;
    for (p = at; p < end; p++)
        fields += *p == ',';
    if (fields < 4 || (fields - 1) % 3 != 0)
        return 0;
    n = (fields - 1) / 3;
    if (!skip_text(&at, end, "time"))
        return 0;
    for (s = 0; s < 3; s++)
        for (i = 1; i <= n; i++) {
            char index[32];
            snprintf(index, sizeof index, "[%lu]", (unsigned long)i);
            if (!skip_text(&at, end, ",") || !skip_text(&at, end, signals[s]) || !skip_text(&at, end, index))
                return 0;
        }
    return at == end ? n : 0;
}

/* -1 and the offset of the first byte where `data` is not UTF-8, with Python's reason. */
static int check_utf8(const unsigned char *data, size_t size, size_t *bad_at, const char **reason)
{
    size_t i = 0;
    while (i < size) {
        unsigned char c = data[i];
        size_t length, k;
        unsigned char low = 0x80, high = 0xbf; /* the allowed range of the second byte */
        if (c < 0x80) {
            i++;
            continue;
        }
        if (c >= 0xc2 && c <= 0xdf)
            length = 2;
        else if (c >= 0xe0 && c <= 0xef) {
            length = 3;
            if (c == 0xe0)
                low = 0xa0; /* overlong */
            else if (c == 0xed)
                high = 0x9f; /* surrogates */
        } else if (c >= 0xf0 && c <= 0xf4) {
            length = 4;
            if (c == 0xf0)
                low = 0x90;
            else if (c == 0xf4)
                high = 0x8f; /* beyond U+10FFFF */
        } else {
            *bad_at = i;
            *reason = "invalid start byte";
            return -1;
        }
        for (k = 1; k < length; k++) {
            unsigned char lowest = k == 1 ? low : 0x80, highest = k == 1 ? high : 0xbf;
            if (i + k >= size) {
                *bad_at = i;
                *reason = "unexpected end of data";
                return -1;
            }
            if (data[i + k] < lowest || data[i + k] > highest) {
                *bad_at = i;
                *reason = "invalid continuation byte";
                return -1;
            }
        }
        i += length;
    }
    return 0;
}

static int matches_word(const char *at, const char *end, const char *word)
{
    size_t length = strlen(word), k;
    if ((size_t)(end - at) != length)
        return 0;
    for (k = 0; k < length; k++)
        if ((at[k] | 0x20) != word[k])
            return 0;
    return 1;
}

enum { NOT_A_NUMBER_TEXT, DECIMAL, INFINITE, NOT_A_NUMBER };

/* What [at, end) is as numpy reads numbers: DECIMAL for [+-] digits [. [digits]] or [+-] . digits with an
 * optional exponent; INFINITE or NOT_A_NUMBER for [+-] inf, infinity, nan in any case (told apart here,
 * not by strtod, whose spelling of them varies between C libraries); else NOT_A_NUMBER_TEXT. */
static int number_kind(const char *at, const char *end)
{
    int digits = 0;
    if (at < end && (*at == '+' || *at == '-'))
        at++;
    if (matches_word(at, end, "inf") || matches_word(at, end, "infinity"))
        return INFINITE;
    if (matches_word(at, end, "nan"))
        return NOT_A_NUMBER;
    while (at < end && *at >= '0' && *at <= '9')
        at++, digits++;
    if (at < end && *at == '.') {
        at++;
        while (at < end && *at >= '0' && *at <= '9')
            at++, digits++;
    }
    if (digits == 0)
        return NOT_A_NUMBER_TEXT;
    if (at < end && (*at == 'e' || *at == 'E')) {
        int exponent_digits = 0;
        at++;
        if (at < end && (*at == '+' || *at == '-'))
            at++;
        while (at < end && *at >= '0' && *at <= '9')
            at++, exponent_digits++;
        if (exponent_digits == 0)
            return NOT_A_NUMBER_TEXT;
    }
    return at == end ? DECIMAL : NOT_A_NUMBER_TEXT;
}

/* Python's repr of the field, as numpy quotes it in "could not convert string ...". */
static void field_repr(const char *at, const char *end, char *text, size_t text_size)
{
    size_t used = 0;
    const char *p;
    int has_single = 0, has_double = 0;
    char quote;
    for (p = at; p < end; p++) {
        has_single |= *p == '\'';
        has_double |= *p == '"';
    }
    quote = has_single && !has_double ? '"' : '\'';
    if (text_size < 8)
        return;
    text[used++] = quote;
    for (p = at; p < end && used + 6 < text_size; p++) {
        unsigned char c = (unsigned char)*p;
        if (c == '\\' || c == (unsigned char)quote) {
            text[used++] = '\\';
            text[used++] = (char)c;
        } else if (c == '\t' || c == '\n' || c == '\r') {
            text[used++] = '\\';
            text[used++] = c == '\t' ? 't' : c == '\n' ? 'n' : 'r';
        } else if (c < 0x20 || c == 0x7f) {
            used += (size_t)snprintf(text + used, text_size - used, "\\x%02x", c);
        } else {
            text[used++] = (char)c;
        }
    }
    text[used++] = quote;
    text[used] = '\0';
}

/* The parsed rows: values of every row while each has `expected` fields (1 + 3 n), else only counted. */
typedef struct {
    double *values;
    size_t expected, capacity_rows, rows, columns;
} Table;

/* Room for the values of row table->rows; NULL when out of memory. */
static double *next_row(Table *table)
{
    if (table->rows == table->capacity_rows) {
        size_t larger = table->capacity_rows == 0 ? 1024 : 2 * table->capacity_rows;
        double *grown;
        if (larger > ((size_t)-1) / (table->expected * sizeof(double)))
            return NULL;
        grown = (double *)realloc(table->values, larger * table->expected * sizeof(double));
        if (grown == NULL)
            return NULL;
        table->values = grown;
        table->capacity_rows = larger;
    }
    return table->values + table->rows * table->expected;
}

/* The first '\n' in [at, end), or NULL. Not memchr: with _GNU_SOURCE, newer glibc headers make it a C11
   _Generic macro, which -std=c99 -Wpedantic refuses. */
static const char *line_end_of(const char *at, const char *end)
{
    for (; at < end; at++) {
        if (*at == '\n') return at;
    }
    return NULL;
}

/* numpy.loadtxt(f, delimiter=",", ndmin=2) on the lines in [at, end). 0, or -1 with loadtxt's reason. */
static int parse_rows(const char *at, const char *end, NumberLocale locale, Table *table, char *reason,
                      size_t reason_size)
{
    while (at < end) {
        const char *line_end = line_end_of(at, end), *content_end, *field, *p;
        double *row = NULL;
        size_t fields = 0;
        if (line_end == NULL)
            line_end = end;
        content_end = line_end;
        if (content_end > at && content_end[-1] == '\r')
            content_end--;
        for (p = at; p < content_end; p++) {
            if (*p == '#') { /* loadtxt's default comment character */
                content_end = p;
                break;
            }
            if (*p == '\r') {
                snprintf(reason, reason_size, "Found an unquoted embedded newline within a single line of input.  "
                                              "This is currently not supported.");
                return -1;
            }
        }
        if (content_end == at) { /* empty lines are skipped; lines of spaces are not */
            at = line_end + (line_end < end);
            continue;
        }
        for (p = at; p <= content_end; p++)
            if (p == content_end || *p == ',')
                fields++;
        if (table->rows == 0 && table->columns == 0)
            table->columns = fields;
        else if (fields != table->columns) {
            snprintf(reason, reason_size, "the number of columns changed from %lu to %lu at row %lu; use `usecols` "
                     "to select a subset and avoid this error", (unsigned long)table->columns,
                     (unsigned long)fields, (unsigned long)(table->rows + 1));
            return -1;
        }
        if (table->columns == table->expected && (row = next_row(table)) == NULL) {
            snprintf(reason, reason_size, "out of memory");
            return -1;
        }
        field = at;
        fields = 0;
        for (p = at; p <= content_end; p++) {
            const char *first, *last;
            if (p != content_end && *p != ',')
                continue;
            first = field;
            last = p;
            while (first < last && is_space(*first))
                first++;
            while (last > first && is_space(last[-1]))
                last--;
            {
                char *parsed_end = NULL;
                double value = 0.0;
                int kind = number_kind(first, last);
                if (kind == DECIMAL) {
                    value = number_parse(first, &parsed_end, locale);
                } else if (kind != NOT_A_NUMBER_TEXT) {
                    value = kind == INFINITE ? HUGE_VAL : NAN;
                    if (*first == '-')
                        value = -value;
                    parsed_end = (char *)last; /* the whole field */
                }
                if (parsed_end != last) {
                    char quoted[96];
                    field_repr(field, p, quoted, sizeof quoted);
                    snprintf(reason, reason_size, "could not convert string %s to float64 at row %lu, column %lu.",
                             quoted, (unsigned long)table->rows, (unsigned long)(fields + 1));
                    return -1;
                }
                if (row != NULL)
                    row[fields] = value;
            }
            fields++;
            field = p + 1;
        }
        table->rows++;
        at = line_end + (line_end < end);
    }
    return 0;
}

static int finish(const char *path, Table *table, Reference *ref, char *msg, size_t msg_size)
{
    const size_t n = table->rows, columns = table->expected, joints = (columns - 1) / 3;
    size_t k, i;
    double step_min, step_max;
    for (k = 0; k < n * columns; k++)
        if (!isfinite(table->values[k])) {
            snprintf(msg, msg_size, "%s: non-finite value on line %lu", path, (unsigned long)(k / columns + 2));
            return -1;
        }
    step_min = step_max = table->values[columns] - table->values[0];
    for (k = 1; k < n; k++) {
        double step = table->values[k * columns] - table->values[(k - 1) * columns];
        if (step <= 0.0) {
            step_min = step;
            break;
        }
        if (step < step_min)
            step_min = step;
        if (step > step_max)
            step_max = step;
    }
    if (table->values[0] != 0.0 || step_min <= 0.0 ||
        step_max - step_min > 1e-9 * (table->values[columns] - table->values[0]) + 1e-12) {
        snprintf(msg, msg_size, "%s: time must start at 0 and be equally spaced", path);
        return -1;
    }
    ref->time = (double *)malloc(n * sizeof(double));
    ref->q_d = (double *)malloc(n * joints * sizeof(double));
    ref->qd_d = (double *)malloc(n * joints * sizeof(double));
    ref->qdd_d = (double *)malloc(n * joints * sizeof(double));
    if (ref->time == NULL || ref->q_d == NULL || ref->qd_d == NULL || ref->qdd_d == NULL) {
        reference_free(ref);
        snprintf(msg, msg_size, "%s: cannot read the reference: out of memory", path);
        return -1;
    }
    for (k = 0; k < n; k++) {
        const double *row = table->values + k * columns;
        ref->time[k] = row[0];
        for (i = 0; i < joints; i++) {
            ref->q_d[k * joints + i] = row[1 + i];
            ref->qd_d[k * joints + i] = row[1 + joints + i];
            ref->qdd_d[k * joints + i] = row[1 + 2 * joints + i];
        }
    }
    ref->n = n;
    ref->dt = ref->time[1] - ref->time[0];
    return 0;
}

int reference_read(const char *path, size_t n_joints, Reference *ref, char *msg, size_t msg_size)
{
    return reference_read_bytes(path, n_joints, ref, NULL, NULL, msg, msg_size);
}

int reference_read_bytes(const char *path, size_t n_joints, Reference *ref, char **bytes, size_t *bytes_size,
                         char *msg, size_t msg_size)
{
    char *data = NULL, reason[256];
    const char *line_end, *first, *last, *end;
    size_t size = 0, bad_at = 0, found;
    const char *utf8_reason = NULL;
    NumberLocale locale;
    Table table = {NULL, 0, 0, 0, 0};
    int result;

    memset(ref, 0, sizeof *ref);
    if (n_joints == 0 || n_joints > REFERENCE_MAX_BYTES) { /* a caller's mistake; the bound keeps 1 + 3 n exact */
        snprintf(msg, msg_size, "%s: cannot read the reference of %lu joints", path, (unsigned long)n_joints);
        return -1;
    }
    table.expected = 1 + 3 * n_joints;
    if (files_read_regular(path, REFERENCE_MAX_BYTES, &data, &size, NULL, reason, sizeof reason) != 0) {
        snprintf(msg, msg_size, "%s: cannot read the reference: %s", path, reason);
        return -1;
    }
    if (check_utf8((const unsigned char *)data, size, &bad_at, &utf8_reason) != 0) {
        snprintf(msg, msg_size, "%s: not a UTF-8 text file (%s at byte %lu)", path, utf8_reason, (unsigned long)bad_at);
        free(data);
        return -1;
    }
    end = data + size;
    line_end = line_end_of(data, end);
    if (line_end == NULL)
        line_end = end;
    first = data;
    last = line_end;
    while (first < last && is_space(*first))
        first++;
    while (last > first && is_space(last[-1]))
        last--;
    found = header_joints(first, last);
    if (found == 0 || found != n_joints) {
        if (found == 0)
            snprintf(msg, msg_size, "%s: header is not 'time,q_d[1],...' with %lu columns", path,
                     (unsigned long)table.expected);
        else
            snprintf(msg, msg_size, "%s: reference has %lu joints, expected %lu", path, (unsigned long)found,
                     (unsigned long)n_joints);
        free(data);
        return -1;
    }
    locale = number_locale_new();
    if (locale == (NumberLocale)0) {
        snprintf(msg, msg_size, "%s: cannot read the reference: no \"C\" locale to parse numbers in", path);
        free(data);
        return -1;
    }
    result = parse_rows(line_end + (line_end < end), end, locale, &table, reason, sizeof reason);
    number_locale_free(locale);
    if (result != 0) {
        snprintf(msg, msg_size, "%s: cannot read the reference: %s", path, reason);
    } else {
        if (table.rows == 0 && table.columns == 0)
            table.columns = 1; /* what loadtxt(ndmin=2) returns for no data: shape (0, 1) */
        if (table.rows < 2 || table.columns != table.expected) {
            snprintf(msg, msg_size, "%s: expected at least 2 rows of %lu values, got (%lu, %lu)", path,
                     (unsigned long)table.expected, (unsigned long)table.rows, (unsigned long)table.columns);
            result = -1;
        } else {
            result = finish(path, &table, ref, msg, msg_size);
        }
    }
    free(table.values);
    if (result == 0 && bytes != NULL) {
        *bytes = data;
        *bytes_size = size;
    } else {
        free(data);
    }
    return result;
}

void reference_free(Reference *ref)
{
    free(ref->time);
    free(ref->q_d);
    free(ref->qd_d);
    free(ref->qdd_d);
    ref->time = ref->q_d = ref->qd_d = ref->qdd_d = NULL;
    ref->n = 0;
    ref->dt = 0.0;
}
