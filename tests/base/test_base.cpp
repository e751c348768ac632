// base: plane geometry, union-find, parallel_for and parallel_sort, atomic files, constants — each against a
// direct computation or an invariant.
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "umbra/base/constants.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/files.hpp"
#include "umbra/base/output_dir.hpp"
#include "umbra/base/geometry2d.hpp"
#include "umbra/base/parallel.hpp"
#include "umbra/base/union_find.hpp"

using namespace umbra;
namespace fs = std::filesystem;

namespace {

Ring square(double x0, double y0, double side) { return {{x0, y0}, {x0 + side, y0}, {x0 + side, y0 + side}, {x0, y0 + side}}; }

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

fs::path fresh_dir(const std::string& name) {
    const fs::path d = fs::path(UMBRA_BINARY_DIR) / "test-base" / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

bool has_temporaries(const fs::path& dir) {
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename().string().find(".tmp-") != std::string::npos) return true;
    return false;
}

}  // namespace

TEST_CASE("plane geometry: areas, orientation, point in ring and polygon, distances", "[base][geometry2d]") {
    const Ring sq = square(0, 0, 2);
    CHECK(signed_area(sq) == Approx(4));
    Ring cw(sq.rbegin(), sq.rend());
    CHECK(signed_area(cw) == Approx(-4));
    CHECK(orient({0, 0}, {1, 0}, {0, 1}) > 0);
    CHECK(orient({0, 0}, {1, 0}, {0, -1}) < 0);
    CHECK(orient({0, 0}, {1, 1}, {2, 2}) == 0);

    CHECK(point_in_ring(sq, {1, 1}));
    CHECK_FALSE(point_in_ring(sq, {3, 1}));
    CHECK_FALSE(point_in_ring(sq, {-0.5, 1}));
    // A polygon with a hole: the hole is outside, the even-odd rule agrees.
    const Rings with_hole{square(0, 0, 4), square(1, 1, 2)};
    CHECK(point_in_polygon(with_hole, {0.5, 0.5}));
    CHECK_FALSE(point_in_polygon(with_hole, {2, 2}));
    CHECK_FALSE(point_in_polygon(with_hole, {5, 5}));
    CHECK(point_in_rings(with_hole, {0.5, 0.5}));
    CHECK_FALSE(point_in_rings(with_hole, {2, 2}));
    CHECK_FALSE(point_in_polygon({}, {0, 0}));

    CHECK(point_segment_distance({0, 1}, {-1, 0}, {1, 0}) == Approx(1));
    CHECK(point_segment_distance({3, 4}, {0, 0}, {0, 0}) == Approx(5));       // degenerate segment: to the point
    CHECK(point_segment_distance({2, 1}, {-1, 0}, {1, 0}) == Approx(std::sqrt(2.0)));  // beyond the end
    CHECK(norm(Vec2{3, 4}) == Approx(5));
    CHECK(cross(Vec2{1, 0}, Vec2{0, 1}) == Approx(1));
}

TEST_CASE("simplify_ring: Douglas–Peucker keeps the corners within the tolerance", "[base][geometry2d][simplify]") {
    // A 10 m square traced with a vertex every 0.5 m and a zig-zag of ±1 cm: at 5 cm the 4 corners remain.
    Ring dense;
    const double side = 10;
    for (int edge = 0; edge < 4; ++edge)
        for (int k = 0; k < 20; ++k) {
            const double t = k * 0.5, wiggle = (k % 2 ? 0.01 : -0.01) * (k > 0);
            Vec2 p;
            switch (edge) {
                case 0: p = {t, wiggle}; break;
                case 1: p = {side + wiggle, t}; break;
                case 2: p = {side - t, side + wiggle}; break;
                default: p = {wiggle, side - t}; break;
            }
            dense.push_back(p);
        }
    const Ring simple = simplify_ring(dense, 0.05);
    REQUIRE(simple.size() == 4);
    CHECK(std::abs(signed_area(simple)) == Approx(100).epsilon(1e-3));
    for (const Vec2& p : dense) {  // every input vertex within the tolerance of the result
        double d = 1e9;
        for (std::size_t i = 0; i < simple.size(); ++i)
            d = std::min(d, point_segment_distance(p, simple[i], simple[(i + 1) % simple.size()]));
        CHECK(d <= 0.05);
    }
    // At a tolerance below the wiggle nothing of the zig-zag goes; at 0 the ring is returned as is.
    CHECK(simplify_ring(dense, 0.001).size() > 60);
    CHECK(simplify_ring(dense, 0).size() == dense.size());
    CHECK(simplify_ring(square(0, 0, 1), 10).size() == 4);  // never below 3 vertices, a square stays
}

TEST_CASE("UnionFind: roots are the smallest members, whatever the order of unions", "[base][union_find]") {
    UnionFind a(10), b(10);
    const std::vector<std::pair<int, int>> pairs{{9, 4}, {4, 7}, {2, 3}, {7, 2}, {5, 6}};
    for (auto [x, y] : pairs) a.unite(std::size_t(x), std::size_t(y));
    for (auto it = pairs.rbegin(); it != pairs.rend(); ++it) b.unite(std::size_t(it->second), std::size_t(it->first));
    for (std::size_t i = 0; i < 10; ++i) CHECK(a.find(i) == b.find(i));
    CHECK(a.find(9) == 2);
    CHECK(a.find(6) == 5);
    CHECK(a.find(0) == 0);
    CHECK_FALSE(a.unite(3, 9));   // already one set
    CHECK(a.unite(0, 9));
    CHECK(a.find(7) == 0);
}

TEST_CASE("parallel_for covers every index once, for any thread count and grain", "[base][parallel]") {
    for (int threads : {1, 2, 3, 0})
        for (std::size_t grain : {1, 7, 1000}) {
            INFO("threads " << threads << ", grain " << grain);
            const std::size_t n = 10007;
            std::vector<std::atomic<int>> hits(n);
            std::atomic<int> empty{0};
            parallel_for(n, grain, threads, [&](std::size_t b, std::size_t e) {
                if (b >= e || e > n) ++empty;
                for (std::size_t i = b; i < e && i < n; ++i) hits[i]++;
            });
            CHECK(std::all_of(hits.begin(), hits.end(), [](const std::atomic<int>& h) { return h.load() == 1; }));
            CHECK(empty.load() == 0);
        }
    parallel_for(0, 1, 0, [](std::size_t, std::size_t) { FAIL("no work for n = 0"); });
}

TEST_CASE("parallel_for and parallel_invoke re-throw a body's exception; worker indices stay in range",
          "[base][parallel]") {
    CHECK_THROWS_AS(parallel_for(1000, 1, 2, [](std::size_t b, std::size_t) {
                        if (b == 500) throw InputError("x", "bad");
                    }),
                    InputError);
    CHECK_THROWS_AS(parallel_invoke([] {}, [] { throw std::runtime_error("b"); }), std::runtime_error);
    int a = 0, b = 0;
    parallel_invoke([&] { a = 1; }, [&] { b = 2; }, 2);
    CHECK(a + b == 3);
    CHECK(thread_count(3) == 3);
    CHECK(thread_count(0) >= 1);
    for (int threads : {1, 2, 0}) {
        const int bound = max_workers(threads);
        std::atomic<int> bad{0};
        parallel_for(64, 1, threads, [&](std::size_t, std::size_t) {
            // Nested, as the study's per-worker caches are used inside the tracer's own parallel work.
            parallel_for(8, 1, 1, [&](std::size_t, std::size_t) {
                if (worker_index() < 0 || worker_index() >= bound) ++bad;
            });
            if (worker_index() < 0 || worker_index() >= bound) ++bad;
        });
        CHECK(bad.load() == 0);
    }
}

TEST_CASE("atomic files: unique temporaries, the old file kept on failure, nothing left behind", "[base][files]") {
    const fs::path dir = fresh_dir("atomic");
    const std::string target = (dir / "out.txt").string();
    write_text_atomically(target, "first\n");
    CHECK(slurp(target) == "first\n");
    // Two temporaries beside one target never share a name (concurrent runs writing the same folder).
    const std::string t1 = make_temp_beside(target), t2 = make_temp_beside(target);
    CHECK(t1 != t2);
    CHECK(fs::perms::owner_read == (fs::status(t1).permissions() & fs::perms::owner_read));
    discard_temp(t1);
    discard_temp(t2);
    // A writer that throws half-way leaves the previous contents and no temporary.
    CHECK_THROWS_AS(write_stream_atomically(target, [](std::ostream& out) {
                        out << "half";
                        throw std::runtime_error("disk gone");
                    }),
                    std::runtime_error);
    CHECK(slurp(target) == "first\n");
    CHECK_FALSE(has_temporaries(dir));
    write_file_atomically(target, [](const std::string& temp) { std::ofstream(temp) << "second\n"; });
    CHECK(slurp(target) == "second\n");
    CHECK_FALSE(has_temporaries(dir));
    // A folder that does not exist: InputError naming the target.
    const std::string missing = (dir / "no-such-folder" / "x.txt").string();
    CHECK_THROWS_WITH(write_text_atomically(missing, "x"), Catch::Contains(missing));
}

TEST_CASE("constants: the no-path value and power_db", "[base][constants]") {
    CHECK(pi == Approx(std::acos(-1.0)).epsilon(1e-16));
    CHECK(two_pi == 2 * pi);
    CHECK(rad_per_deg * 180 == Approx(pi));
    CHECK(speed_of_light_m_s == 299792458.0);
    CHECK(power_db(1) == 0);
    CHECK(power_db(1e-3) == Approx(-30));
    CHECK(power_db(0) == no_path_db);
    CHECK(power_db(-1) == no_path_db);
    CHECK(power_db(1e-40) == no_path_db);   // −400 dB is clamped
    CHECK(std::isnan(power_db(std::nan(""))) == false);
    CHECK(power_db(std::nan("")) == no_path_db);
}
TEST_CASE("parallel_sort: sorted, a permutation, and ties in one order for any thread count",
          "[base][parallel]") {
    std::uint64_t state = 12345;
    auto next = [&] {
        state = state * 6364136223846793005ull + 1442695040888963407ull;   // Knuth's MMIX LCG
        return state >> 11;
    };
    // Around the run length (2^14) and over several merge rounds.
    for (std::size_t n : {0, 1, 1000, 16384, 16385, 100000, 300001}) {
        INFO("n = " << n);
        std::vector<std::uint64_t> keys(n);
        for (auto& k : keys) k = next();
        std::vector<std::uint64_t> sorted = keys;
        std::sort(sorted.begin(), sorted.end());
        // (key with many ties, original position), compared on the key only.
        using Tied = std::pair<std::uint64_t, std::size_t>;
        std::vector<Tied> tied(n);
        for (std::size_t i = 0; i < n; ++i) tied[i] = {keys[i] % 97, i};
        std::vector<Tied> tied_sorted = tied;
        std::sort(tied_sorted.begin(), tied_sorted.end());
        const auto by_key = [](const Tied& a, const Tied& b) { return a.first < b.first; };
        std::vector<Tied> tied_one_thread;
        for (int threads : {1, 2, 3, 0}) {
            INFO("threads = " << threads);
            std::vector<std::uint64_t> k = keys;
            parallel_sort(k, threads);
            CHECK(k == sorted);
            std::vector<Tied> t = tied;
            parallel_sort(t, threads, by_key);
            CHECK(std::is_sorted(t.begin(), t.end(), by_key));
            std::vector<Tied> t_full = t;
            std::sort(t_full.begin(), t_full.end());
            CHECK(t_full == tied_sorted);   // a permutation of the input
            if (threads == 1) tied_one_thread = t;
            else CHECK(t == tied_one_thread);
        }
    }
}


// ---- the output folder (umbra/base/output_dir.hpp) ----

namespace {

void put(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::vector<std::string> temp_files_in(const fs::path& d) {
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(d))
        if (e.path().filename().string().find(".tmp-") != std::string::npos) found.push_back(e.path().string());
    return found;
}

/// The pid of a process that has exited (and been reaped): no process has it right now.
long dead_pid() {
    const pid_t child = ::fork();
    if (child == 0) ::_exit(0);
    int status = 0;
    ::waitpid(child, &status, 0);
    return long(child);
}

}  // namespace

TEST_CASE("is_umbra_temp_name: only the atomic writers' own temporaries", "[base][files][output]") {
    CHECK(is_umbra_temp_name("coverage.tif.tmp-Ab12Cd"));
    CHECK(is_umbra_temp_name("coverage.tif.tmp-Ab12Cd.aux.xml"));
    CHECK(is_umbra_temp_name(fs::path(make_temp_beside((fresh_dir("temp-name") / "x.csv").string())).filename().string()));
    CHECK_FALSE(is_umbra_temp_name("notes.tmp-1"));
    CHECK_FALSE(is_umbra_temp_name("my.tmp-abcdefg"));
    CHECK_FALSE(is_umbra_temp_name("my.tmp-abc_ef"));
    CHECK_FALSE(is_umbra_temp_name(".tmp-abcdef"));
    CHECK_FALSE(is_umbra_temp_name("coverage.tif"));
}

TEST_CASE("OutputFolder: a second run into a locked folder is refused, naming the first's pid", "[base][output]") {
    const fs::path d = fresh_dir("out-lock");
    {
        OutputFolder first(d.string(), "a.toml");
        CHECK(fs::exists(d / OutputFolder::lock_name));
        try {
            OutputFolder second(d.string(), "b.toml");
            FAIL("the second run was let in");
        } catch (const InputError& e) {
            CHECK_THAT(e.what(), Catch::Matchers::Contains(d.string()));
            CHECK_THAT(e.what(), Catch::Matchers::Contains("another umbra run (pid " + std::to_string(::getpid()) + ")"));
        }
    }
    CHECK_FALSE(fs::exists(d / OutputFolder::lock_name));  // released
    CHECK_NOTHROW(OutputFolder(d.string(), "c.toml"));
}

TEST_CASE("OutputFolder: a lock file a killed run left does not block; a held one does, from another process",
          "[base][output]") {
    const fs::path d = fresh_dir("out-stale-lock");
    put(d / OutputFolder::lock_name, std::to_string(dead_pid()) + "\n");  // the file stays, its flock died with it
    {
        OutputFolder f(d.string(), "a.toml");
        CHECK(slurp(d / OutputFolder::lock_name) == std::to_string(::getpid()) + "\n");
        // Another process (a forked child) is refused while this one holds the folder.
        const pid_t child = ::fork();
        if (child == 0) {
            int code = 1;
            try {
                OutputFolder g(d.string(), "b.toml");
            } catch (const InputError& e) {
                code = std::string(e.what()).find("another umbra run (pid " + std::to_string(::getppid()) + ")") !=
                               std::string::npos ? 0 : 2;
            }
            ::_exit(code);
        }
        int status = -1;
        ::waitpid(child, &status, 0);
        CHECK(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 0);
    }
}

TEST_CASE("OutputFolder: manifest.json last; the previous run's leftovers go, the user's files stay",
          "[base][output]") {
    const fs::path d = fresh_dir("out-manifest");
    put(d / "notes.txt", "mine");  // a user's file: no manifest names it
    {
        OutputFolder f(d.string(), "first.toml");
        write_text_atomically((d / "a.csv").string(), "aaa");
    }
    CHECK_FALSE(fs::exists(d / OutputFolder::manifest_name));  // a run without commit leaves no manifest
    {
        OutputFolder f(d.string(), "first.toml");
        write_text_atomically((d / "a.csv").string(), "aaa");
        write_text_atomically((d / "b.csv").string(), "bbbbb");
        f.commit({(d / "a.csv").string(), "b.csv"});
    }
    const std::string m1 = slurp(d / OutputFolder::manifest_name);
    CHECK_THAT(m1, Catch::Matchers::Contains("\"scenario\": \"first.toml\""));
    CHECK_THAT(m1, Catch::Matchers::Contains("\"umbra_version\""));
    CHECK_THAT(m1, Catch::Matchers::Contains("\"started_utc\""));
    CHECK_THAT(m1, Catch::Matchers::Contains("\"finished_utc\""));
    CHECK_THAT(m1, Catch::Matchers::Contains("\"path\": \"a.csv\",\n      \"size\": 3"));
    CHECK_THAT(m1, Catch::Matchers::Contains("\"path\": \"b.csv\",\n      \"size\": 5"));
    CHECK(m1.find("notes.txt") == std::string::npos);
    {
        OutputFolder f(d.string(), "second.toml");
        CHECK_FALSE(fs::exists(d / OutputFolder::manifest_name));  // incomplete while the run goes
        write_text_atomically((d / "a.csv").string(), "a2");
        f.commit({(d / "a.csv").string()});
    }
    CHECK(fs::exists(d / "a.csv"));
    CHECK_FALSE(fs::exists(d / "b.csv"));  // named by the previous manifest, not written this time
    CHECK(slurp(d / "notes.txt") == "mine");
    const std::string m2 = slurp(d / OutputFolder::manifest_name);
    CHECK_THAT(m2, Catch::Matchers::Contains("second.toml"));
    CHECK(m2.find("b.csv") == std::string::npos);
    CHECK_FALSE(fs::exists(d / OutputFolder::previous_manifest_name));
}

TEST_CASE("OutputFolder: after a killed run the next one still removes what the last complete run named",
          "[base][output]") {
    const fs::path d = fresh_dir("out-killed");
    {
        OutputFolder f(d.string(), "s.toml");
        write_text_atomically((d / "a.csv").string(), "a");
        write_text_atomically((d / "b.csv").string(), "b");
        f.commit({"a.csv", "b.csv"});
    }
    { OutputFolder killed(d.string(), "s.toml"); }  // no commit: as if killed after opening
    CHECK_FALSE(fs::exists(d / OutputFolder::manifest_name));
    {
        OutputFolder f(d.string(), "s.toml");
        write_text_atomically((d / "a.csv").string(), "a");
        f.commit({"a.csv"});
    }
    CHECK_FALSE(fs::exists(d / "b.csv"));
    CHECK(fs::exists(d / OutputFolder::manifest_name));
}

TEST_CASE("OutputFolder: a manifest naming files outside the folder removes nothing there", "[base][output]") {
    const fs::path d = fresh_dir("out-hostile");
    const fs::path outside = fresh_dir("out-hostile-victim") / "keep.txt";
    put(outside, "keep");
    // A folder of the user's that is a link leading out of the output folder.
    fs::create_directory_symlink(outside.parent_path(), d / "tiles");
    put(d / OutputFolder::manifest_name,
        "{\"umbra_version\": \"0\", \"files\": [{\"path\": \"../out-hostile-victim/keep.txt\", \"size\": 4}, "
        "{\"path\": \"" + outside.string() + "\", \"size\": 4}, {\"path\": \"tiles/keep.txt\", \"size\": 4}]}");
    {
        OutputFolder f(d.string(), "s.toml");
        f.commit({});
    }
    CHECK(fs::exists(outside));
}

TEST_CASE("OutputFolder: a manifest.json umbra did not write is refused and kept", "[base][output]") {
    const fs::path d = fresh_dir("out-foreign");
    put(d / "data.csv", "theirs");
    const std::string theirs = "{\"files\": [{\"path\": \"data.csv\"}]}";
    put(d / OutputFolder::manifest_name, theirs);
    CHECK_THROWS_WITH(OutputFolder(d.string(), "s.toml"), Catch::Matchers::Contains("not written by umbra"));
    CHECK(slurp(d / OutputFolder::manifest_name) == theirs);
    CHECK(slurp(d / "data.csv") == "theirs");
    CHECK_FALSE(fs::exists(d / OutputFolder::lock_name));
}

TEST_CASE("OutputFolder: stale temporaries of a killed run are removed, other files are not", "[base][output]") {
    const fs::path d = fresh_dir("out-temps");
    fs::create_directories(d / "mitsuba" / "meshes");
    for (const char* n : {"coverage.tif.tmp-Ab12Cd", "coverage.tif.tmp-Zz99zz.aux.xml", "mitsuba/meshes/x.ply.tmp-q1w2e3"})
        put(d / n, "partial");
    for (const char* n : {"notes.tmp-1", "my.tmp-abcdefg", "report.tmp", "data.tmp-202401"}) put(d / n, "user");
    // The last complete run wrote coverage.tif and the PLY: their temporaries are umbra's; data.tmp-202401 looks
    // like one but no manifest names "data", so it is the user's.
    put(d / OutputFolder::manifest_name,
        "{\"umbra_version\": \"0\", \"files\": [{\"path\": \"coverage.tif\"}, {\"path\": \"mitsuba/meshes/x.ply\"}]}");
    std::vector<std::string> notes;
    { OutputFolder f(d.string(), "s.toml", [&](const std::string& n) { notes.push_back(n); }); }
    CHECK_FALSE(fs::exists(d / "coverage.tif.tmp-Ab12Cd"));
    CHECK_FALSE(fs::exists(d / "coverage.tif.tmp-Zz99zz.aux.xml"));
    CHECK_FALSE(fs::exists(d / "mitsuba/meshes/x.ply.tmp-q1w2e3"));
    for (const char* n : {"notes.tmp-1", "my.tmp-abcdefg", "report.tmp", "data.tmp-202401"}) CHECK(slurp(d / n) == "user");
    REQUIRE(notes.size() == 1);
    CHECK_THAT(notes[0], Catch::Matchers::Contains("removed 3 temporary file(s)"));
}

TEST_CASE("OutputFolder: a folder that cannot be created or written is an error naming it", "[base][output]") {
    const fs::path d = fresh_dir("out-unwritable");
    put(d / "a-file", "x");
    SECTION("the parent is a file") {
        const std::string out = (d / "a-file" / "out").string();
        try {
            OutputFolder f(out, "s.toml");
            FAIL("no error");
        } catch (const InputError& e) {
            CHECK_THAT(e.what(), Catch::Matchers::Contains(out));
            CHECK_THAT(e.what(), Catch::Matchers::Contains("cannot create the output folder"));
        }
    }
    SECTION("the folder is a file") {
        try {
            OutputFolder f((d / "a-file").string(), "s.toml");
            FAIL("no error");
        } catch (const InputError& e) {
            CHECK_THAT(e.what(), Catch::Matchers::Contains("a-file"));
        }
    }
    SECTION("a read-only folder") {
        const fs::path ro = d / "ro";
        fs::create_directories(ro);
        fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
        // Root ignores permissions: a read-only file system mounted there stands in, where mounting is allowed.
        bool mounted = false;
        if (::geteuid() == 0) mounted = ::mount("tmpfs", ro.c_str(), "tmpfs", MS_RDONLY, "size=64k") == 0;
        if (::geteuid() == 0 && !mounted) {
            WARN("running as root without mount: permissions do not stop writes, the read-only case is not checked");
        } else {
            try {
                OutputFolder f(ro.string(), "s.toml");
                FAIL("no error");
            } catch (const InputError& e) {
                CHECK_THAT(e.what(), Catch::Matchers::Contains(ro.string()));
                CHECK_THAT(e.what(), Catch::Matchers::Contains("the output folder is not writable"));
            }
        }
        if (mounted) ::umount(ro.c_str());
        fs::permissions(ro, fs::perms::owner_all);
    }
}

TEST_CASE("write_text_atomically on a full disk: an error naming the file and the reason, the old file kept",
          "[base][files]") {
    const fs::path d = fresh_dir("full-disk");
    const fs::path target = d / "big.csv";
    put(target, "old");
    // A file size limit in a child process stands in for a full disk: writes past it fail with EFBIG.
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
        std::signal(SIGXFSZ, SIG_IGN);
        const rlimit lim{4096, 4096};
        ::setrlimit(RLIMIT_FSIZE, &lim);
        try {
            write_text_atomically(target.string(), std::string(1 << 20, 'x'));
        } catch (const InputError& e) {
            const std::string m = e.what();
            const bool ok = m.find(target.string()) != std::string::npos && m.find("write failed") != std::string::npos &&
                            m.find(std::strerror(EFBIG)) != std::string::npos;
            ::_exit(ok ? 0 : 2);
        } catch (...) {
            ::_exit(3);
        }
        ::_exit(1);  // no error
    }
    int status = 0;
    ::waitpid(child, &status, 0);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);  // 1: no error, 2: the message lacks the file or the reason
    CHECK(slurp(target) == "old");
    CHECK(temp_files_in(d).empty());
}
