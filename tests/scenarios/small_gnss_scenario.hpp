// The small Taunton scene (tests/data/taunton_small) under the 2012-10-31 GPS broadcast ephemeris, one hour from
// 00:00 UTC, receivers 1.5 m above a grid of `spacing_m`: the GNSS speed tests' fixture (test_gnss_speed*.cpp).
#pragma once
#include <filesystem>
#include <string>

#include "umbra/scenarios/scenario.hpp"

namespace umbra_test {

inline umbra::scenarios::Scenario small_gnss_scenario(const std::string& name, double spacing_m) {
    const std::string small = std::string(UMBRA_TEST_DATA_DIR) + "/taunton_small";
    const std::string text =
        "version = 1\nname = \"" + name + "\"\n"
        "[terrain]\ndem = \"" + small + "/dtm.tif\"\n"
        "[buildings]\nfootprints = \"" + small + "/buildings.geojson\"\nid_attribute = \"ogc_fid\"\n"
        "default_height_m = 8.0\n"
        "[constellation]\nephemeris = \"" + std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012/brdc3050.12n\"\n"
        "start = \"2012-10-31T00:00:00Z\"\nend = \"2012-10-31T01:00:00Z\"\n"
        "[receivers]\ngrid_spacing_m = " + std::to_string(spacing_m) + "\nheight_m = 1.5\n";
    return umbra::scenarios::parse_scenario_text(text, (std::filesystem::path(UMBRA_BINARY_DIR) / (name + ".toml")).string());
}

}  // namespace umbra_test
