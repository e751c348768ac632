// libFuzzer harness: slice-contour files. parse_contour_stacks detects the format from the content, so one harness
// covers all of them (umbra text, umbra JSON, DICOM RT-structure text dump and its JSON form); the corpus holds seeds
// of each. Parsed stacks go through the writer (which must round-trip) and orientation/nesting of every slice.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/modeling/slices.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    umbra::fuzz::input_errors_only([&] {
        auto stacks = umbra::modeling::parse_contour_stacks(text, "fuzz.contours");
        const std::string again = umbra::modeling::format_contour_stacks(stacks);
        try {
            umbra::modeling::parse_contour_stacks(again, "fuzz.contours (formatted)");
        }
        catch (const umbra::InputError& e) {
            umbra::fuzz::finding(std::string("format_contour_stacks output does not parse: ") + e.what());
        }
        std::size_t contours = 0;
        for (auto& stack : stacks)
            for (auto& slice : stack.slices) {
                contours += slice.contours.size();
                if (contours > 2000) return;  // nesting is O(n^2) in contours: keep an input's cost bounded
                umbra::modeling::orient_and_nest(slice, stack.source);
            }
    });
    return 0;
}
