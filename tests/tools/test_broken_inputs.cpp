// The named broken-input set (tests/data/broken/cases.txt, written by generate.py there): each case runs
// build/tools/umbra on a bad input a user could make and asserts the exit status and that stderr + stdout name the
// file (line, key or feature) and the offending value. A crash, a hang (killed after 120 s: status 124), a
// bad_alloc ("error: internal", status 1) or a vaguer message fails its case.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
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
