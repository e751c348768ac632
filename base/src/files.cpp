#include "umbra/base/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "umbra/base/error.hpp"

namespace umbra {
namespace {

std::string folder_of(const std::string& path) {
    const std::string f = std::filesystem::path(path).parent_path().string();
    return f.empty() ? "." : f;
}

}  // namespace

std::string make_temp_beside(const std::string& path) {
    if (path.empty()) throw InputError("", "cannot write a file with an empty name");
    std::string pattern = path + ".tmp-XXXXXX";
    const int fd = ::mkstemp(pattern.data());
    if (fd < 0)
        throw InputError(path, std::string("cannot create a temporary file in folder '") + folder_of(path) +
                                   "': " + std::strerror(errno));
    // mkstemp creates 0600; outputs are ordinary files others may read.
    ::fchmod(fd, 0644);
    ::close(fd);
    return pattern;
}

void commit_temp(const std::string& temp, const std::string& path) {
    if (std::rename(temp.c_str(), path.c_str()) != 0) {
        const int e = errno;
        discard_temp(temp);
        throw InputError(path, std::string("cannot rename the temporary file onto it: ") + std::strerror(e));
    }
}

void discard_temp(const std::string& temp) noexcept {
    std::remove(temp.c_str());
    std::remove((temp + ".aux.xml").c_str());
}

void write_file_atomically(const std::string& path, const std::function<void(const std::string&)>& write) {
    const std::string temp = make_temp_beside(path);
    TempGuard guard(temp);
    write(temp);
    // The data reach the disk before the rename makes them visible, so a crash leaves the old file or the new one.
    // A full disk may only show at fsync (delayed allocation): then the temporary is dropped, never renamed.
    const int fd = ::open(temp.c_str(), O_RDONLY);
    if (fd >= 0) {
        const int rc = ::fsync(fd);
        const int e = errno;
        ::close(fd);
        if (rc != 0 && e != EINVAL && e != EROFS)
            throw InputError(path, std::string("write failed (") + std::strerror(e) +
                                       "); the previous file, if any, is left in place");
    }
    commit_temp(temp, path);
    guard.release();
}

void write_stream_atomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
    write_file_atomically(path, [&](const std::string& temp) {
        std::ofstream out(temp, std::ios::binary | std::ios::trunc);
        if (!out) throw InputError(path, "cannot open the temporary file '" + temp + "' for writing");
        errno = 0;
        write(out);
        out.flush();
        int e = errno;
        if (out) {
            out.close();  // flushes what is left; a failure here is a failed write too
            e = errno;
        }
        if (!out)
            throw InputError(path, std::string("write failed (disk full or I/O error: ") +
                                       (e != 0 ? std::strerror(e) : "stream error") +
                                       "); the previous file, if any, is left in place");
    });
}

void write_text_atomically(const std::string& path, const std::string& content) {
    write_stream_atomically(path, [&](std::ostream& out) { out.write(content.data(), std::streamsize(content.size())); });
}

}  // namespace umbra
