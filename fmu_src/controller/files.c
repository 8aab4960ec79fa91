/* Bounded reads of regular files and atomic replacement of regular files (see files.h, ilc_fmi/files/regular.py). */
#ifdef _WIN32
#define _CRT_RAND_S /* rand_s: random numbers without global state */
#else
#define _POSIX_C_SOURCE 200809L /* open, fstat, lstat, fsync, strerror_r (the XSI one) */
#endif

#include "files.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <fcntl.h>
#include <io.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <windows.h>
#else
#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#endif

/* Descriptors are not inherited by programs the host starts (as Python's os.open). */
#ifdef O_CLOEXEC
#define OPEN_CLOEXEC O_CLOEXEC
#else
#define OPEN_CLOEXEC 0
#endif

/* Longest reason kept from the operating system. */
#define REASON_SIZE 128

static void set_msg(char *msg, size_t msg_size, const char *text)
{
    if (msg != NULL && msg_size > 0)
        snprintf(msg, msg_size, "%s", text);
}

/* strerror is not thread-safe; both replacements below are. */
static void errno_text(int error, char *text, size_t text_size)
{
#ifdef _WIN32
    if (strerror_s(text, text_size, error) != 0)
        snprintf(text, text_size, "error %d", error);
#else
    if (strerror_r(error, text, text_size) != 0)
        snprintf(text, text_size, "error %d", error);
#endif
}

static void set_errno_msg(char *msg, size_t msg_size, int error)
{
    char text[REASON_SIZE];
    errno_text(error, text, sizeof text);
    set_msg(msg, msg_size, text);
}

/* n with thousands separators, as Python's f"{n:,}". */
static void format_thousands(unsigned long long n, char *text, size_t text_size)
{
    char reversed[40];
    size_t length = 0, i;
    int digits = 0;
    do {
        if (digits > 0 && digits % 3 == 0)
            reversed[length++] = ',';
        reversed[length++] = (char)('0' + (int)(n % 10));
        n /= 10;
        digits++;
    } while (n > 0);
    if (text_size == 0)
        return;
    for (i = 0; i < length && i + 1 < text_size; i++)
        text[i] = reversed[length - 1 - i];
    text[i] = '\0';
}

#ifdef _WIN32

/* A malloc'ed UTF-16 copy of a UTF-8 path, or NULL with msg set. */
static wchar_t *wide_path(const char *path, char *msg, size_t msg_size)
{
    int count = MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, NULL, 0);
    wchar_t *wide;
    if (count <= 0) {
        set_msg(msg, msg_size, "path is not valid UTF-8");
        return NULL;
    }
    wide = (wchar_t *)malloc((size_t)count * sizeof(wchar_t));
    if (wide == NULL) {
        set_msg(msg, msg_size, "out of memory");
        return NULL;
    }
    if (MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, wide, count) != count) {
        free(wide);
        set_msg(msg, msg_size, "path is not valid UTF-8");
        return NULL;
    }
    return wide;
}

static void set_windows_msg(char *msg, size_t msg_size, const char *what, DWORD error)
{
    char text[REASON_SIZE];
    DWORD length = FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, error, 0, text,
                                  (DWORD)sizeof text, NULL);
    while (length > 0 && (text[length - 1] == '\n' || text[length - 1] == '\r' || text[length - 1] == '.'))
        text[--length] = '\0';
    if (length == 0)
        snprintf(text, sizeof text, "Windows error %lu", (unsigned long)error);
    if (msg != NULL && msg_size > 0)
        snprintf(msg, msg_size, "%s: %s", what, text);
}

static int open_for_reading(const char *path, char *msg, size_t msg_size, int *error)
{
    wchar_t *wide = wide_path(path, msg, msg_size);
    int fd;
    if (wide == NULL) {
        *error = 0;
        return -1;
    }
    fd = _wopen(wide, _O_RDONLY | _O_BINARY | _O_NOINHERIT);
    *error = errno;
    free(wide);
    return fd;
}

static int close_file(int fd) { return _close(fd); }
static long read_some(int fd, char *buffer, size_t count)
{
    return (long)_read(fd, buffer, (unsigned)(count > 0x40000000u ? 0x40000000u : count));
}

#else

static int open_for_reading(const char *path, char *msg, size_t msg_size, int *error)
{
    /* O_NONBLOCK: opening a FIFO without a writer returns at once instead of waiting for one. */
    int fd = open(path, O_RDONLY | O_NONBLOCK | OPEN_CLOEXEC);
    (void)msg;
    (void)msg_size;
    *error = errno;
    return fd;
}

static int close_file(int fd) { return close(fd); }
static long read_some(int fd, char *buffer, size_t count)
{
    return (long)read(fd, buffer, count > 0x40000000u ? 0x40000000u : count);
}

#endif

/* What a non-regular file is, in Python's words (files._kind). */
#ifndef _WIN32
static const char *kind_of(mode_t mode)
{
    if (S_ISLNK(mode))
        return "symbolic link";
    if (S_ISDIR(mode))
        return "directory";
    if (S_ISFIFO(mode))
        return "FIFO";
    if (S_ISCHR(mode))
        return "character device";
    if (S_ISBLK(mode))
        return "block device";
    if (S_ISSOCK(mode))
        return "socket";
    return "special file";
}
#endif

/* Whether the open file is a regular file (else msg says what it is) and its size. */
static int check_regular(int fd, unsigned long long *file_size, char *msg, size_t msg_size)
{
#ifdef _WIN32
    struct _stat64 info;
    DWORD type;
    if (_fstat64(fd, &info) != 0) {
        set_errno_msg(msg, msg_size, errno);
        return -1;
    }
    type = GetFileType((HANDLE)_get_osfhandle(fd));
    if ((info.st_mode & _S_IFMT) != _S_IFREG || type != FILE_TYPE_DISK) {
        const char *kind = (info.st_mode & _S_IFMT) == _S_IFDIR ? "directory"
                           : type == FILE_TYPE_PIPE             ? "FIFO"
                           : type == FILE_TYPE_CHAR             ? "character device"
                                                                : "special file";
        char text[64];
        snprintf(text, sizeof text, "not a regular file (%s)", kind);
        set_msg(msg, msg_size, text);
        return -1;
    }
    *file_size = (unsigned long long)info.st_size;
#else
    struct stat info;
    if (fstat(fd, &info) != 0) {
        set_errno_msg(msg, msg_size, errno);
        return -1;
    }
    if (!S_ISREG(info.st_mode)) {
        char text[64];
        snprintf(text, sizeof text, "not a regular file (%s)", kind_of(info.st_mode));
        set_msg(msg, msg_size, text);
        return -1;
    }
    *file_size = (unsigned long long)info.st_size;
#endif
    return 0;
}

int files_read_regular(const char *path, size_t max_bytes, char **data, size_t *size, int *not_found,
                       char *msg, size_t msg_size)
{
    unsigned long long file_size = 0;
    char *buffer = NULL;
    size_t capacity, filled = 0;
    int fd, error = 0;

    *data = NULL;
    *size = 0;
    if (not_found != NULL)
        *not_found = 0;
    fd = open_for_reading(path, msg, msg_size, &error);
    if (fd < 0) {
        if (error != 0) {
            if (error == ENOENT && not_found != NULL)
                *not_found = 1;
            set_errno_msg(msg, msg_size, error);
        }
        return -1;
    }
    if (check_regular(fd, &file_size, msg, msg_size) != 0)
        goto fail;
    if (file_size > (unsigned long long)max_bytes) {
        char actual[40], allowed[40], text[128];
        format_thousands(file_size, actual, sizeof actual);
        format_thousands((unsigned long long)max_bytes, allowed, sizeof allowed);
        snprintf(text, sizeof text, "%s bytes, larger than the %s allowed", actual, allowed);
        set_msg(msg, msg_size, text);
        goto fail;
    }
    if (max_bytes > (size_t)-1 / 2) /* keeps max_bytes + 2 below */
        max_bytes = (size_t)-1 / 2;
    /* Room for the size fstat gave, one more byte to see a file that grew, and the final NUL. */
    capacity = (size_t)file_size + 2;
    buffer = (char *)malloc(capacity);
    if (buffer == NULL) {
        set_msg(msg, msg_size, "out of memory");
        goto fail;
    }
    for (;;) {
        long count;
        if (filled > max_bytes) {
            char allowed[40], text[128];
            format_thousands((unsigned long long)max_bytes, allowed, sizeof allowed);
            snprintf(text, sizeof text, "larger than the %s bytes allowed", allowed);
            set_msg(msg, msg_size, text);
            goto fail;
        }
        if (filled + 1 == capacity) { /* grew while we read: keep reading up to max_bytes + 1 */
            size_t larger = capacity + (capacity >> 1) + 64;
            char *grown;
            if (larger > max_bytes + 2)
                larger = max_bytes + 2;
            grown = (char *)realloc(buffer, larger);
            if (grown == NULL) {
                set_msg(msg, msg_size, "out of memory");
                goto fail;
            }
            buffer = grown;
            capacity = larger;
        }
        count = read_some(fd, buffer + filled, capacity - 1 - filled);
        if (count < 0) {
            if (errno == EINTR)
                continue;
            set_errno_msg(msg, msg_size, errno);
            goto fail;
        }
        if (count == 0)
            break;
        filled += (size_t)count;
    }
    close_file(fd);
    buffer[filled] = '\0';
    *data = buffer;
    *size = filled;
    return 0;

fail:
    free(buffer);
    close_file(fd);
    return -1;
}

/* ---- atomic write ---- */

/* splitmix64's finaliser: every input bit affects every output bit. */
static unsigned long mix_bits(unsigned long long mix)
{
    mix ^= mix >> 30;
    mix *= 0xbf58476d1ce4e5b9ull;
    mix ^= mix >> 27;
    mix *= 0x94d049bb133111ebull;
    mix ^= mix >> 31;
    return (unsigned long)(mix & 0xffffffffu);
}

/* A 32-bit number for the temporary file's name. It need not be secret: O_EXCL refuses an existing
 * name and a collision is retried with another number. Time, process and a stack address (which
 * differs between threads) need no state shared between calls. */
static unsigned long random_suffix(unsigned attempt)
{
#ifdef _WIN32
    unsigned int value = 0;
    if (rand_s(&value) == 0)
        return (unsigned long)value;
    return mix_bits((unsigned long long)GetTickCount64() ^ ((unsigned long long)GetCurrentProcessId() << 32) ^
                    (unsigned long long)(size_t)&value ^ ((unsigned long long)attempt << 48));
#else
    struct timespec now;
    if (clock_gettime(CLOCK_REALTIME, &now) != 0) {
        now.tv_sec = 0;
        now.tv_nsec = 0;
    }
    return mix_bits((unsigned long long)now.tv_sec * 1000000007ull ^ (unsigned long long)now.tv_nsec ^
                    ((unsigned long long)getpid() << 32) ^ (unsigned long long)(size_t)&now ^
                    ((unsigned long long)attempt << 48));
#endif
}

/* The temporary name ".<name>.<8 hex>.part" beside path, malloc'ed, or NULL. */
static char *temporary_name(const char *path, unsigned attempt)
{
    const char *name = path, *p;
    size_t directory_length, length;
    char *tmp;
    for (p = path; *p != '\0'; p++)
#ifdef _WIN32
        if (*p == '/' || *p == '\\' || *p == ':')
#else
        if (*p == '/')
#endif
            name = p + 1;
    directory_length = (size_t)(name - path);
    length = strlen(path) + 16;
    tmp = (char *)malloc(length);
    if (tmp == NULL)
        return NULL;
    memcpy(tmp, path, directory_length);
    snprintf(tmp + directory_length, length - directory_length, ".%s.%08lx.part", name, random_suffix(attempt));
    return tmp;
}

static int write_all(int fd, const void *data, size_t size)
{
    const char *bytes = (const char *)data;
    while (size > 0) {
        size_t chunk = size > 0x40000000u ? 0x40000000u : size;
#ifdef _WIN32
        int written = _write(fd, bytes, (unsigned)chunk);
#else
        ssize_t written = write(fd, bytes, chunk);
#endif
        if (written < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        bytes += written;
        size -= (size_t)written;
    }
    return 0;
}

#ifdef _WIN32

int files_write_atomically(const char *path, const void *data, size_t size, char *msg, size_t msg_size)
{
    wchar_t *target = wide_path(path, msg, msg_size), *tmp_wide = NULL;
    char *tmp = NULL;
    DWORD attributes;
    int fd = -1, created = 0;
    unsigned attempt;

    if (target == NULL)
        return -1;
    attributes = GetFileAttributesW(target);
    {
        const char *kind = NULL;
        /* Devices (NUL, CON, COM1) and pipes show as such only to GetFileType on an open handle; the
         * handle opens the link itself, not its target, and with no access rights. */
        HANDLE handle = CreateFileW(target, 0, FILE_SHARE_READ | FILE_SHARE_WRITE | FILE_SHARE_DELETE, NULL,
                                    OPEN_EXISTING, FILE_FLAG_OPEN_REPARSE_POINT | FILE_FLAG_BACKUP_SEMANTICS, NULL);
        if (attributes != INVALID_FILE_ATTRIBUTES && (attributes & FILE_ATTRIBUTE_REPARSE_POINT))
            kind = "symbolic link";
        else if (attributes != INVALID_FILE_ATTRIBUTES && (attributes & FILE_ATTRIBUTE_DIRECTORY))
            kind = "directory";
        else if (handle != INVALID_HANDLE_VALUE && GetFileType(handle) == FILE_TYPE_CHAR)
            kind = "character device";
        else if (handle != INVALID_HANDLE_VALUE && GetFileType(handle) == FILE_TYPE_PIPE)
            kind = "FIFO";
        if (handle != INVALID_HANDLE_VALUE)
            CloseHandle(handle);
        if (kind != NULL) {
            char text[96];
            snprintf(text, sizeof text, "is a %s, not a regular file: not replaced", kind);
            set_msg(msg, msg_size, text);
            free(target);
            return -1;
        }
    }
    for (attempt = 0; attempt < 100; attempt++) {
        free(tmp);
        free(tmp_wide);
        tmp_wide = NULL;
        tmp = temporary_name(path, attempt);
        if (tmp == NULL) {
            set_msg(msg, msg_size, "out of memory");
            goto fail;
        }
        tmp_wide = wide_path(tmp, msg, msg_size);
        if (tmp_wide == NULL)
            goto fail;
        fd = _wopen(tmp_wide, _O_WRONLY | _O_CREAT | _O_EXCL | _O_BINARY | _O_NOINHERIT, _S_IREAD | _S_IWRITE);
        if (fd >= 0 || errno != EEXIST)
            break;
    }
    if (fd < 0) {
        set_errno_msg(msg, msg_size, errno);
        goto fail;
    }
    created = 1;
    if (write_all(fd, data, size) != 0 || _commit(fd) != 0) {
        set_errno_msg(msg, msg_size, errno);
        goto fail;
    }
    if (_close(fd) != 0) {
        fd = -1;
        set_errno_msg(msg, msg_size, errno);
        goto fail;
    }
    fd = -1;
    if (!MoveFileExW(tmp_wide, target, MOVEFILE_REPLACE_EXISTING | MOVEFILE_WRITE_THROUGH)) {
        set_windows_msg(msg, msg_size, "cannot rename the temporary file", GetLastError());
        goto fail;
    }
    free(tmp);
    free(tmp_wide);
    free(target);
    return 0;

fail:
    if (fd >= 0)
        _close(fd);
    if (created) /* never a file of the same name that someone else made */
        _wunlink(tmp_wide);
    free(tmp);
    free(tmp_wide);
    free(target);
    return -1;
}

#else

/* fsync the directory holding path, so that the rename itself survives a crash. */
static int sync_directory(const char *path)
{
    const char *name = path, *p;
    char *directory;
    size_t length;
    int fd, result, error;
    for (p = path; *p != '\0'; p++)
        if (*p == '/')
            name = p + 1;
    length = (size_t)(name - path);
    directory = (char *)malloc(length + 2);
    if (directory == NULL) {
        errno = ENOMEM;
        return -1;
    }
    if (length == 0) {
        directory[0] = '.';
        directory[1] = '\0';
    } else {
        memcpy(directory, path, length);
        directory[length] = '\0';
    }
    fd = open(directory, O_RDONLY | OPEN_CLOEXEC);
    error = errno;
    free(directory);
    if (fd < 0) {
        errno = error;
        return -1;
    }
    result = fsync(fd);
    error = errno;
    close(fd);
    errno = error;
    return result;
}

int files_write_atomically(const char *path, const void *data, size_t size, char *msg, size_t msg_size)
{
    struct stat existing;
    char *tmp = NULL;
    int fd = -1, error;
    unsigned attempt;

    /* lstat: a symbolic link is refused too, as renaming over it would replace the link, not its target. */
    if (lstat(path, &existing) == 0) {
        if (!S_ISREG(existing.st_mode)) {
            char text[96];
            snprintf(text, sizeof text, "is a %s, not a regular file: not replaced", kind_of(existing.st_mode));
            set_msg(msg, msg_size, text);
            return -1;
        }
    } else if (errno != ENOENT) {
        set_errno_msg(msg, msg_size, errno);
        return -1;
    }
    for (attempt = 0; attempt < 100; attempt++) {
        free(tmp);
        tmp = temporary_name(path, attempt);
        if (tmp == NULL) {
            set_msg(msg, msg_size, "out of memory");
            return -1;
        }
        /* O_EXCL never follows a link; 0666 lets the umask decide the permissions. */
        fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | OPEN_CLOEXEC, 0666);
        if (fd >= 0 || errno != EEXIST)
            break;
    }
    if (fd < 0) {
        error = errno;
        free(tmp);
        set_errno_msg(msg, msg_size, error);
        return -1;
    }
    if (write_all(fd, data, size) != 0 || fsync(fd) != 0) {
        error = errno;
        close(fd);
        goto fail;
    }
    if (close(fd) != 0) {
        error = errno;
        goto fail;
    }
    if (rename(tmp, path) != 0) {
        error = errno;
        goto fail;
    }
    free(tmp);
    if (sync_directory(path) != 0) {
        set_errno_msg(msg, msg_size, errno);
        return -1;
    }
    return 0;

fail:
    unlink(tmp);
    free(tmp);
    set_errno_msg(msg, msg_size, error);
    return -1;
}

#endif
