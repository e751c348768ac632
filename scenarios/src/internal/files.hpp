// Atomic file replacement shared by the output writers: write "NAME.tmp-XXXXXX" beside the target, then rename.
#pragma once
#include <string>

namespace umbra::scenarios::internal {

/// Creates an empty, uniquely named temporary file beside `path` ("PATH.tmp-XXXXXX") and returns its name.
/// Throws InputError naming `path` when the folder cannot be written.
std::string make_temp_beside(const std::string& path);

/// Renames `temp` onto `path` (atomic on POSIX within one file system); removes `temp` and throws InputError on failure.
void commit_temp(const std::string& temp, const std::string& path);

/// Removes `temp` (and any GDAL side-car "TEMP.aux.xml"); never throws. For clean-up on error paths.
void discard_temp(const std::string& temp) noexcept;

/// Removes a temp file unless released: RAII clean-up for writers that may throw half-way.
class TempGuard {
public:
    explicit TempGuard(std::string temp) : m_temp(std::move(temp)) {}
    ~TempGuard() { if (!m_temp.empty()) discard_temp(m_temp); }
    TempGuard(const TempGuard&) = delete;
    TempGuard& operator=(const TempGuard&) = delete;
    void release() { m_temp.clear(); }

private:
    std::string m_temp;
};

}  // namespace umbra::scenarios::internal
