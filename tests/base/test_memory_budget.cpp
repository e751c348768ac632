// The memory budget (base/memory_budget.hpp): sizes parsed with their units, the default from the machine's memory,
// and the sized refusal.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "support/errors.hpp"
#include "umbra/base/error.hpp"
#include "umbra/base/memory_budget.hpp"

using namespace umbra;
using Catch::Matchers::Contains;

TEST_CASE("memory sizes: units are powers of 1024, bad text names itself", "[base][memory]") {
    CHECK(parse_memory_size("8G", "--max-memory") == (std::uint64_t(8) << 30));
    CHECK(parse_memory_size("512M", "x") == (std::uint64_t(512) << 20));
    CHECK(parse_memory_size("1.5GiB", "x") == (std::uint64_t(3) << 29));
    CHECK(parse_memory_size("64k", "x") == 65536);
    CHECK(parse_memory_size("2TB", "x") == (std::uint64_t(2) << 40));
    CHECK(parse_memory_size("4000000", "x") == 4000000);
    CHECK(parse_memory_size("100b", "x") == 100);
    for (const char* bad : {"", "G", "12X", "1.2.3G", "-5G", "8 G", "nan", "1e3"})
        CHECK_THAT(test::error_of([&] { parse_memory_size(bad, "--max-memory"); }),
                   Contains("--max-memory: '" + std::string(bad) + "' is not a memory size"));
    CHECK_THAT(test::error_of([&] { parse_memory_size("0", "--max-memory"); }), Contains("below one byte"));
    CHECK_THAT(test::error_of([&] { parse_memory_size("99999999T", "--max-memory"); }), Contains("larger than"));
}

TEST_CASE("memory budget: default from the machine, a set limit, sized refusals", "[base][memory]") {
    const std::uint64_t phys = physical_memory_bytes();
    REQUIRE(phys > (std::uint64_t(64) << 20));  // any machine that runs the tests
    CHECK(default_memory_limit_bytes() == std::uint64_t(double(phys) * default_memory_fraction));
    CHECK(memory_limit_bytes() == default_memory_limit_bytes());
    set_memory_limit(std::uint64_t(1) << 30);
    CHECK(memory_limit_bytes() == (std::uint64_t(1) << 30));
    CHECK_NOTHROW(check_memory(double(std::uint64_t(1) << 30), "f", "x"));
    const std::string e = test::error_of([] { check_memory(3.0 * double(std::uint64_t(1) << 30), "grid.asc", "a raster"); });
    CHECK_THAT(e, Contains("grid.asc: a raster would need 3 GiB, the limit is 1 GiB (--max-memory"));
    // Products of input counts beyond 2^64, and NaN, are refused too.
    CHECK_THROWS_AS(check_memory(1e30, "f", "x"), InputError);
    CHECK_THROWS_AS(check_memory(std::numeric_limits<double>::quiet_NaN(), "f", "x"), InputError);
    CHECK_THROWS_AS(check_memory(std::numeric_limits<double>::infinity(), "f", "x"), InputError);
    // The message names the option the limit came from.
    set_memory_limit(std::uint64_t(1) << 30, "--max-memory-per-rank");
    const std::string per_rank = test::error_of([] { check_memory(3.0 * double(std::uint64_t(1) << 30), "f", "x"); });
    CHECK_THAT(per_rank, Contains("the limit is 1 GiB (--max-memory-per-rank)"));
    CHECK_THAT(per_rank, !Contains("(--max-memory)"));
    set_memory_limit(0);
    CHECK(memory_limit_bytes() == default_memory_limit_bytes());
    CHECK_THAT(test::error_of([] { check_memory(1e30, "f", "x"); }), Contains("(--max-memory; default"));
    CHECK(memory_text(1536.0 * 1024 * 1024) == "1.5 GiB");
    CHECK(memory_text(300) == "300 bytes");
}
