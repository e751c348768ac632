// The named broken-input set (tests/data/broken/cases.txt, written by generate.py there): each case runs
// build/tools/umbra on a bad input a user could make and asserts the exit status and that stderr + stdout name the
// file (line, key or feature) and the offending value. A crash, a hang (killed after 120 s: status 124), a
// bad_alloc ("error: internal", status 1) or a vaguer message fails its case.
#include <catch2/catch.hpp>

#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tools/cli_support.hpp"

namespace fs = std::filesystem;

namespace {

struct BrokenCase {
    std::string name, args;
    int status = 0;
    std::vector<std::string> expect;
    int line = 0;
};

std::string trim(const std::string& s) {
    const auto a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) return "";
    return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

std::vector<std::string> split(const std::string& s, const std::string& sep) {
    std::vector<std::string> parts;
    std::size_t at = 0;
    for (auto pos = s.find(sep); pos != std::string::npos; pos = s.find(sep, at)) {
        parts.push_back(trim(s.substr(at, pos - at)));
        at = pos + sep.size();
    }
    parts.push_back(trim(s.substr(at)));
    return parts;
}

std::vector<BrokenCase> read_cases(const std::string& path) {
    std::ifstream in(path);
    REQUIRE(in);
    std::vector<BrokenCase> cases;
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
        ++number;
        if (trim(line).empty() || trim(line)[0] == '#') continue;
        const auto f = split(line, " | ");
        INFO(path << ":" << number << ": " << line);
        REQUIRE(f.size() == 4);
        BrokenCase c;
        c.name = f[0];
        c.status = std::stoi(f[1]);
        c.expect = split(f[2], " && ");
        c.args = f[3];
        c.line = number;
        cases.push_back(c);
    }
    return cases;
}

void replace_all(std::string& s, const std::string& from, const std::string& to) {
    for (auto pos = s.find(from); pos != std::string::npos; pos = s.find(from, pos + to.size())) s.replace(pos, from.size(), to);
}

}  // namespace

TEST_CASE("named broken inputs: exit status and a message naming the file, place and value", "[tools][broken]") {
    const std::string dir = std::string(UMBRA_TEST_DATA_DIR) + "/broken";
    const std::vector<BrokenCase> cases = read_cases(dir + "/cases.txt");
    REQUIRE(cases.size() >= 100);
    std::set<std::string> names;
    for (const auto& c : cases) CHECK(names.insert(c.name).second);  // unique names

    const fs::path work = fs::path(UMBRA_BINARY_DIR) / "broken-cases";
    fs::remove_all(work);
    fs::create_directories(work);
    const std::string fifo = (work / "fifo").string();
    REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
    // Inputs that cannot be committed, written into @W@ (this run's folder): every templates/NAME.in of the set with
    // @FIFO@ and @B@ replaced (scenarios naming the FIFO as their DEM, pattern file, ...), and a scenario holding an
    // unknown key of 10 MB (the did-you-mean search must stay bounded in cost).
    const fs::path generated = work / "generated";
    fs::create_directories(generated);
    for (const auto& e : fs::directory_iterator(dir + "/templates")) {
        if (e.path().extension() != ".in") continue;
        std::string text = umbra::test::slurp(e.path());
        replace_all(text, "@FIFO@", fifo);
        replace_all(text, "@B@", dir);
        std::ofstream(generated / e.path().stem()) << text;
    }
    std::ofstream(generated / "unknown_key_10mb.toml") << "version = 1\n" << std::string(10u << 20, 'k') << " = 1\n";

    std::size_t passed = 0;
    for (const auto& c : cases) {
        const fs::path out = work / c.name;
        std::string args = c.args;
        replace_all(args, "@B@", dir);
        replace_all(args, "@OUT@", (out / "out").string());
        replace_all(args, "@FIFO@", fifo);
        replace_all(args, "@W@", generated.string());
        fs::create_directories(out);
        const std::string cmd = "timeout 120 " + std::string(UMBRA_TOOL_PATH) + " " + args + " >" +
                                (out / "stdout").string() + " 2>" + (out / "stderr").string() + " </dev/null";
        const int raw = std::system(cmd.c_str());
        const int status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
        const std::string text = umbra::test::slurp(out / "stderr") + umbra::test::slurp(out / "stdout");
        INFO("case " << c.name << " (cases.txt:" << c.line << "): umbra " << args << "\n--- output:\n" << text);
        bool ok = status == c.status;
        CHECK(status == c.status);
        for (const auto& e : c.expect) {
            const bool has = text.find(e) != std::string::npos;
            ok = ok && has;
            CHECK_THAT(text, Catch::Contains(e));
        }
        // An error is reported as umbra's own, never as an internal failure.
        CHECK(text.find("error: internal") == std::string::npos);
        passed += ok;
    }
    WARN(passed << " of " << cases.size() << " broken-input cases as expected");
}

// Issue 17: "a full disk is a clear error and no partial file is renamed into place". The disk is a 512 KiB tmpfs
// where this process may mount one (root), else an injected write failure: a file size limit (ulimit -f, SIGXFSZ
// ignored, so that writes past it fail with EFBIG as on a full disk). The small Taunton run writes ~4.4 MB, so it
// fails part-way: the error names the file and the reason, and every file left in the folder is complete (the same
// bytes as an unhindered run's), with no temporary, no lock and no manifest.json (the run did not finish).
TEST_CASE("umbra run on a full disk: a clear error naming the file, only complete files left", "[tools][broken][output]") {
    const fs::path work = fs::path(UMBRA_BINARY_DIR) / "broken-full-disk";
    if (fs::exists(work / "disk")) ::umount((work / "disk").c_str());
    fs::remove_all(work);
    fs::create_directories(work / "disk");
    const std::string scenario = std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small/small.toml";
    const fs::path ref = work / "ref";
    const std::string tool = UMBRA_TOOL_PATH;
    REQUIRE(std::system((tool + " run " + scenario + " --out " + ref.string() + " --quiet >/dev/null 2>&1").c_str()) == 0);

    const bool tmpfs = ::geteuid() == 0 && ::mount("tmpfs", (work / "disk").c_str(), "tmpfs", 0, "size=512k") == 0;
    const fs::path out = work / "disk" / "out";
    const std::string run = "run " + scenario + " --out " + out.string() + " --quiet";
    const std::string cmd = tmpfs ? tool + " " + run
                                  : "trap '' XFSZ; ulimit -f 1024; exec " + tool + " " + run;  // 512 KiB (dash) per file
    const int raw = std::system(("sh -c \"" + cmd + "\" >" + (work / "stdout").string() + " 2>" + (work / "stderr").string()).c_str());
    const int status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    const std::string err = umbra::test::slurp(work / "stderr");
    INFO((tmpfs ? "a 512 KiB tmpfs" : "ulimit -f (no tmpfs: not root or mount refused)") << "\n" << err);
    CHECK(status == 2);
    CHECK_THAT(err, Catch::Contains("error: " + out.string() + "/"));
    CHECK_THAT(err, Catch::Contains("write failed"));
    CHECK_THAT(err, Catch::Contains(std::strerror(tmpfs ? ENOSPC : EFBIG)));
    CHECK(err.find("error: internal") == std::string::npos);
    std::size_t complete = 0, files = 0;
    for (const auto& e : fs::recursive_directory_iterator(out)) {
        if (!e.is_regular_file()) continue;
        const std::string rel = e.path().lexically_relative(out).string();
        INFO(rel);
        ++files;
        CHECK(rel.find(".tmp-") == std::string::npos);   // no temporary left
        CHECK(rel != "manifest.json");                     // not finished: no manifest
        CHECK(rel != ".umbra-lock");                       // the lock is released on the error
        const bool same = fs::exists(ref / rel) && umbra::test::slurp(e.path()) == umbra::test::slurp(ref / rel);
        CHECK(same);                                       // no partial file renamed into place
        complete += same;
    }
    std::size_t ref_files = 0;
    for (const auto& e : fs::recursive_directory_iterator(ref)) ref_files += e.is_regular_file();
    CHECK(files < ref_files);   // the disk did fill: the run stopped part-way
    WARN(complete << " complete file(s) of " << ref_files << " before the disk was full");
    if (tmpfs) ::umount((work / "disk").c_str());
}
