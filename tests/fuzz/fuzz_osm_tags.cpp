// libFuzzer harness: OSM tag text (geo/osm_tags.hpp) and the building height rules that read it (footprints.hpp,
// FootprintReadOptions: height, building:height, building:levels × storey + roof:height / roof:levels, the
// `other_tags` hstore of GDAL's OSM driver). Two parts per input:
//  1. the whole input as text: parse_hstore (pairs it returns, written back as hstore, must parse to the same
//     pairs) and parse_length_m with and without units (a length it accepts is finite; one accepted without a unit
//     is accepted with the same value when units are allowed);
//  2. (FuzzedDataProvider) the attribute values of one square GeoJSON building — height, building:height,
//     building:levels, roof:height, roof:levels and other_tags, each absent, a JSON string or a JSON number —
//     through read_footprints (a scratch file): a footprint without `problem` has a finite height in
//     (0, k_max_building_height_m].
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <fuzzer/FuzzedDataProvider.h>

#include "fuzz_common.hpp"
#include "umbra/geo/footprints.hpp"
#include "umbra/geo/osm_tags.hpp"

namespace {

using umbra::fuzz::finding;
namespace geo = umbra::geo;

std::string hstore_quoted(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
    }
    return out + "\"";
}

std::string json_string(const std::string& s) {
    std::string out = "\"";
    for (unsigned char c : s) {
        if (c == '"' || c == '\\') out += '\\', out += char(c);
        else if (c < 0x20) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", c);
            out += b;
        } else {
            out += char(c);
        }
    }
    return out + "\"";
}

/// A JSON number token (RFC 8259 grammar), so that it can be written unquoted.
bool json_number(const std::string& s) {
    std::size_t i = 0;
    auto digits = [&] {
        const std::size_t b = i;
        while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
        return i > b;
    };
    if (i < s.size() && s[i] == '-') ++i;
    if (i < s.size() && s[i] == '0') ++i;
    else if (!digits()) return false;
    if (i < s.size() && s[i] == '.') {
        ++i;
        if (!digits()) return false;
    }
    if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
        ++i;
        if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
        if (!digits()) return false;
    }
    return i == s.size() && s.size() < 40;
}

void text_parsers(const std::string& text) {
    std::vector<geo::OsmTag> tags;
    std::string error;
    if (geo::parse_hstore(text, tags, error)) {
        std::string again;
        for (const geo::OsmTag& t : tags)
            again += (again.empty() ? "" : ", ") + hstore_quoted(t.key) + "=>" + (t.is_null ? "NULL" : hstore_quoted(t.value));
        std::vector<geo::OsmTag> back;
        if (!geo::parse_hstore(again, back, error) || back.size() != tags.size())
            finding("hstore pairs written back do not parse to the same pairs: " + error);
        for (std::size_t k = 0; k < tags.size(); ++k)
            if (back[k].key != tags[k].key || back[k].value != tags[k].value || back[k].is_null != tags[k].is_null)
                finding("hstore pair " + std::to_string(k) + " reads back differently");
    }
    double plain = 0, with_unit = 0;
    const bool ok_plain = geo::parse_length_m(text, plain, false);
    const bool ok_unit = geo::parse_length_m(text, with_unit, true);
    if ((ok_plain && !std::isfinite(plain)) || (ok_unit && !std::isfinite(with_unit)))
        finding("parse_length_m accepted a length that is not finite");
    if (ok_plain && (!ok_unit || plain != with_unit))
        finding("parse_length_m: a bare number is read differently when units are allowed");
}

const umbra::fuzz::ScratchFile g_file("osm-tags", ".geojson");

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    CPLSetConfigOption("CPL_DEBUG", "OFF");
    CPLPushErrorHandler(CPLQuietErrorHandler);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    text_parsers(std::string(reinterpret_cast<const char*>(data), size));

    FuzzedDataProvider in(data, size);
    static const char* const keys[] = {"height", "building:height", "building:levels", "roof:height", "roof:levels",
                                       "other_tags"};
    std::string properties = "\"id\": \"b\", \"building\": \"yes\"";
    for (const char* key : keys) {
        const int form = in.ConsumeIntegralInRange<int>(0, 2);  // 0 absent, 1 string, 2 number when it is one
        const std::string value = in.ConsumeRandomLengthString(64);
        if (form == 0) continue;
        properties += std::string(", \"") + key + "\": " + (form == 2 && json_number(value) ? value : json_string(value));
    }
    const std::string doc =
        "{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\", \"properties\": {" + properties +
        "}, \"geometry\": {\"type\": \"Polygon\", \"coordinates\": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]}}]}\n";
    umbra::fuzz::input_errors_only([&] {
        geo::FootprintReadOptions options;
        options.storey_height_m = in.ConsumeBool() ? 3.0 : 2.5;
        for (const geo::Footprint& fp : geo::read_footprints(g_file.write(doc), options)) {
            if (!fp.problem.empty()) continue;
            if (!(std::isfinite(fp.height_m) && fp.height_m > 0 && fp.height_m <= geo::k_max_building_height_m))
                finding("footprint " + fp.id + " accepted with height " + std::to_string(fp.height_m) + " m (" +
                        fp.height_source + ")");
        }
    });
    return 0;
}
