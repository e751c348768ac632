// libFuzzer harness: antenna pattern files (raytrace/antenna.hpp) — the CSV grid (complex or gain + phase) and
// MSI/Planet files — through their readers (the same bytes are given to both, as a scratch file: the readers take
// a path), then what a scenario does with them: grid_pattern / msi_pattern evaluated over the whole sphere. A pattern
// a reader accepts must give a finite field and gain everywhere (the tracer multiplies every path by it), and an MSI file
// written back by write_msi must read back to the same numbers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/antenna.hpp"

namespace {

using umbra::fuzz::finding;
namespace rt = umbra::raytrace;

void check_finite(const rt::AntennaPattern& p, const char* what) {
    // θ over [0, π] and φ over [−π, 2π] (a φ outside [0, 2π) is wrapped by the patterns).
    for (int i = 0; i <= 12; ++i)
        for (int j = -6; j <= 12; ++j) {
            const double theta = umbra::pi * i / 12.0, phi = umbra::pi * j / 6.0 + 0.1;
            const rt::FarField f = p.field(theta, phi);
            if (!(std::isfinite(f.theta.real()) && std::isfinite(f.theta.imag()) && std::isfinite(f.phi.real()) &&
                  std::isfinite(f.phi.imag()) && std::isfinite(rt::gain_of(f))))
                finding(std::string(what) + ": a pattern the reader accepted has a non-finite field at theta " +
                        std::to_string(theta) + ", phi " + std::to_string(phi));
        }
}

const umbra::fuzz::ScratchFile g_input("antenna-input");
const umbra::fuzz::ScratchFile g_copy("antenna-copy", ".msi");

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string& path = g_input.write(std::string(reinterpret_cast<const char*>(data), size));
    umbra::fuzz::input_errors_only([&] {
        const auto pattern = rt::grid_pattern(rt::read_pattern_csv(path));
        check_finite(*pattern, "CSV");
        pattern->description();
    });
    umbra::fuzz::input_errors_only([&] {
        const rt::MsiPattern m = rt::read_msi(path);
        rt::Source::Polarization pol = rt::Source::Polarization::vertical;
        rt::msi_polarization(m.polarization_text, pol);
        check_finite(*rt::msi_pattern(m, pol), "MSI");
        rt::write_msi(g_copy.path(), m);
        const rt::MsiPattern back = rt::read_msi(g_copy.path());
        if (back.gain_dbi != m.gain_dbi || back.horizontal != m.horizontal || back.vertical != m.vertical ||
            back.frequency_mhz != m.frequency_mhz)
            finding("an MSI pattern written by write_msi reads back to other numbers");
    });
    return 0;
}
