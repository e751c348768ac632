// Input-file checks shared by every geo reader (internal/input_file.hpp).
#include "internal/input_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"

namespace umbra::geo::internal {

std::string byte_text(double bytes) {
    char buf[64];
    if (bytes >= double(k_gib))
        std::snprintf(buf, sizeof buf, "%.4g GiB", bytes / double(k_gib));
    else if (bytes >= double(k_mib))
        std::snprintf(buf, sizeof buf, "%.4g MiB", bytes / double(k_mib));
    else
        std::snprintf(buf, sizeof buf, "%.0f bytes", bytes);
    return buf;
}

void check_regular_file(const std::string& path, const char* what, std::uint64_t max_bytes, bool allow_directory) {
    if (path.rfind("/vsi", 0) == 0) return;  // GDAL's virtual file systems
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return;  // missing or unreadable: the reader's "cannot open" names it
    std::string kind;
    if (S_ISDIR(st.st_mode)) {
        if (allow_directory) return;
        kind = "a directory";
    }
    else if (S_ISFIFO(st.st_mode)) kind = "a FIFO (named pipe)";
    else if (S_ISCHR(st.st_mode)) kind = "a character device";
    else if (S_ISBLK(st.st_mode)) kind = "a block device";
    else if (S_ISSOCK(st.st_mode)) kind = "a socket";
    else if (!S_ISREG(st.st_mode)) kind = "not a regular file";
    if (!kind.empty())
        throw InputError(path, std::string("is ") + kind + "; a regular file is expected as the " + what);
    const auto size = static_cast<std::uint64_t>(st.st_size);
    if (size > max_bytes)
        throw InputError(path, std::string("the ") + what + " is " + byte_text(double(size)) + " (" +
                                   std::to_string(size) + " bytes); at most " + byte_text(double(max_bytes)) +
                                   " is accepted");
}

std::string read_text_file(const std::string& path, const char* what, std::uint64_t max_bytes) {
    check_regular_file(path, what, max_bytes);
    // The text is held whole and its readers split it into lines: at least twice the file's size.
    std::error_code ec;
    const std::uint64_t size = std::filesystem::file_size(path, ec);
    if (!ec) check_memory(2.0 * double(size), path, std::string("reading the ") + what + " (" + byte_text(double(size)) + ")");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, std::string("cannot open ") + what);
    const std::uint64_t first = ec ? 64 * k_mib : size + 1;
    std::string text(std::size_t(std::min<std::uint64_t>(max_bytes, first)), '\0');
    std::size_t used = 0;
    while (in) {
        if (used == text.size()) {
            if (text.size() > max_bytes) break;
            text.resize(std::size_t(std::min<std::uint64_t>(max_bytes + 1, 2 * std::uint64_t(text.size()))));
        }
        in.read(&text[used], std::streamsize(text.size() - used));
        used += std::size_t(in.gcount());
    }
    if (used > max_bytes)
        throw InputError(path, std::string("the ") + what + " grew past " + byte_text(double(max_bytes)) +
                                   " while being read; at most that is accepted");
    text.resize(used);
    return text;
}

}  // namespace umbra::geo::internal
