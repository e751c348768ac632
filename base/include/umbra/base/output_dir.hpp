// The output folder of one run (README.md, Outputs): one writer at a time, a manifest that names a complete run.
//
// Contract of a folder umbra writes into:
//  * Opening it creates it, proves it writable (a probe file is created and removed) and takes the lock file
//    ".umbra-lock" (O_EXCL, holding the pid). A second run into the same folder is refused while the first's pid is
//    alive; the lock of a run that was killed is taken over, with a note.
//  * Temporary files a killed run left behind (umbra's own pattern "NAME.tmp-XXXXXX", see files.hpp) are removed.
//  * The previous run's "manifest.json" is set aside before any output is replaced, so while a run is going (or
//    after it was killed) the folder has no manifest.json: it reads as incomplete.
//  * commit() removes the files the previous manifest named that this run did not write (never a file no manifest
//    names: users may keep their own files in the folder), then writes manifest.json LAST: the umbra version, the
//    scenario, start and end time and every file written with its size.
#pragma once
#include <functional>
#include <set>
#include <string>
#include <vector>

namespace umbra {

/// True for a file name umbra's atomic writers use for their temporaries: "NAME.tmp-XXXXXX" (6 characters from
/// mkstemp's alphabet [A-Za-z0-9]), optionally with GDAL's ".aux.xml" side-car suffix.
bool is_umbra_temp_name(const std::string& file_name);

class OutputFolder {
public:
    static constexpr const char* manifest_name = "manifest.json";
    static constexpr const char* lock_name = ".umbra-lock";
    /// The previous manifest while a run is going (read again if that run is killed).
    static constexpr const char* previous_manifest_name = ".umbra-previous-manifest.json";

    using Note = std::function<void(const std::string&)>;

    /// Opens `dir` for one run of `scenario_path`. Throws InputError naming the folder when it cannot be created or
    /// written, when another live run holds its lock (an flock, released by the kernel when a run dies), or when a
    /// manifest.json there was not written by umbra. Temporaries "NAME.tmp-XXXXXX" a killed run left beside files
    /// the previous manifest names are removed; no other file is. `note` receives one-line remarks.
    OutputFolder(std::string dir, std::string scenario_path, Note note = {});
    ~OutputFolder();  ///< releases the lock; without commit() the folder stays without manifest.json
    OutputFolder(const OutputFolder&) = delete;
    OutputFolder& operator=(const OutputFolder&) = delete;

    const std::string& dir() const { return m_dir; }

    /// Finishes the run: `written` are the files this run wrote (paths inside dir(), as handed to the writers, or
    /// relative to it). Removes the previous run's files not among them (never through a link leading out of the
    /// folder), then writes manifest.json.
    void commit(const std::vector<std::string>& written);

private:
    std::string m_dir, m_scenario, m_started;
    std::set<std::string> m_previous;  ///< files (relative to m_dir) the previous manifest named
    bool m_locked = false;
    int m_lock_fd = -1;  ///< the flock'ed lock file, open while the object lives
    Note m_note;
};

}  // namespace umbra
