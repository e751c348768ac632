// Atomic output files: every writer writes to a uniquely named temporary file beside its target
// ("NAME.tmp-XXXXXX", so concurrent runs never collide), then renames it onto the target (atomic on POSIX within one
// file system) after an fsync. A reader never sees a half-written file, a failed write leaves the previous file in
// place, and a crash leaves either the old contents or the new ones.
#pragma once
#include <functional>
#include <ostream>
#include <string>

namespace umbra {

/// Creates an empty, uniquely named temporary file beside `path` ("PATH.tmp-XXXXXX", mode 0644) and returns its name.
/// Throws InputError naming `path` when the folder cannot be written.
std::string make_temp_beside(const std::string& path);

/// Renames `temp` onto `path`; removes `temp` and throws InputError on failure.
void commit_temp(const std::string& temp, const std::string& path);

/// Removes `temp` (and a GDAL side-car "TEMP.aux.xml"); never throws. For clean-up on error paths.
void discard_temp(const std::string& temp) noexcept;

/// Removes a temporary file unless released: RAII clean-up for writers that may throw half-way.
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

/// Writes `path` atomically through `write(temp_path)`, which fills the named temporary file by any means (GDAL,
/// a library writer). The temporary is removed if `write` throws.
void write_file_atomically(const std::string& path, const std::function<void(const std::string& temp_path)>& write);

/// Writes `path` atomically through a binary std::ostream; a stream error (a full disk: at write, close or fsync)
/// becomes InputError naming `path` and the system's reason, and the temporary is removed, never renamed into place.
void write_stream_atomically(const std::string& path, const std::function<void(std::ostream& out)>& write);

/// Writes `content` to `path` atomically.
void write_text_atomically(const std::string& path, const std::string& content);

}  // namespace umbra
