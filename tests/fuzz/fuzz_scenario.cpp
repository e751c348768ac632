// libFuzzer harness: scenario text through toml++ into the typed scenario reader (every key, type, range and
// cross-check). The text is read as if it were tests/data/scenarios/fuzz.toml, so relative data paths of the seeds
// (data/dem.asc, ...) resolve as in the committed scenarios.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/scenarios/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    umbra::fuzz::input_errors_only(
        [&] { umbra::scenarios::parse_scenario_text(text, UMBRA_TEST_DATA_DIR "/scenarios/fuzz.toml"); });
    return 0;
}
