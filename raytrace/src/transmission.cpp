// Transmission through walls and roofs (tracer.hpp "Transmission"): the candidate generator of T, T-T, … (the LOS
// ray cast again past each surface it hits) and of R-T / T-R (a first-order reflection's legs walked the same way).
// Each crossing becomes a GeometryInteraction of kind transmission; the field stage (field.cpp) applies the
// single-layer slab's T_TE / T_TM of ITU-R P.2040-3 §2.2.1.4 (slab.hpp). A straight crossing keeps the path's
// free-space length (T is referred to the unobstructed wave).
#include "internal/transmission.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/context.hpp"
#include "umbra/raytrace/scene.hpp"

namespace umbra::raytrace::internal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Appends the crossings `from[first .. last)` in reverse order (legs are walked from their far end towards the
/// source side or from the receiver), as transmission interactions of propagation direction k.
void add_crossings(const Context& c, const Vec3& origin, const Vec3& dir, const std::vector<Crossing>& crossings,
                   const Vec3& k, PathGeometry& g) {
    for (auto it = crossings.rbegin(); it != crossings.rend(); ++it) {
        GeometryInteraction& t = g.add(Interaction::Kind::transmission);
        t.point = origin + it->t * dir;
        t.triangle = it->triangle;
        t.material = c.scene.material_index_of(it->triangle);
        t.k_in = t.k_out = k;
        t.normal = c.scene.triangle_normal(it->triangle);
    }
}

}  // namespace

std::shared_ptr<const TransmissionSetup> set_up_transmission(const Context& c) {
    if (!transmission_active(c.scene, c.options)) return nullptr;
    auto s = std::make_shared<TransmissionSetup>();
    s->max_transmissions = c.options.max_transmissions;
    s->with_reflection = c.options.transmission_with_reflection;
    const auto& materials = c.scene.materials();
    s->transmits.assign(materials.size(), false);
    for (std::size_t m = 0; m < materials.size(); ++m) s->transmits[m] = material_transmits(materials[m]);
    return s;
}

bool walk_leg(const Context& c, const Vec3& origin, const Vec3& dir, double t_min, double t_max, int budget,
              std::vector<Crossing>& out) {
    out.clear();
    const TransmissionSetup& s = *c.transmission;
    double t = t_min;
    for (;;) {
        if (!(t < t_max)) return true;
        const Hit h = c.scene.intersect(origin, dir, t, t_max);
        if (!h.hit) return true;
        if (!s.transmits[c.scene.material_index_of(h.triangle)]) return false;
        if (int(out.size()) == budget) return false;
        out.push_back({h.distance, h.triangle});
        // Past this surface: anything within 2·surface_offset_m of it (a screen's reversed twin, the neighbour across
        // a shared edge) is the same crossing.
        t = h.distance + 2 * surface_offset_m(origin + h.distance * dir);
    }
}

void transmission_paths(const Context& c, const Vec3& rx, std::vector<PathGeometry>& out) {
    // The LOS ray of line_of_sight16: from rx towards the source, stopping surface_offset_m short of both ends.
    Vec3 dir = c.u;
    double t_max = kInf;
    if (!c.plane) {
        const Vec3 d = c.source.position - rx;
        const double len = norm(d);
        if (!(len > 0)) return;
        dir = d / len;
        t_max = len - surface_offset_m(c.source.position);
    }
    thread_local std::vector<Crossing> crossings;
    if (!walk_leg(c, rx, dir, surface_offset_m(rx), t_max, c.transmission->max_transmissions, crossings)) return;
    if (crossings.empty()) return;
    PathGeometry& g = out.emplace_back();
    g.type = PathType::transmission;
    const Vec3 k = -dir;
    add_crossings(c, rx, dir, crossings, k, g);
    g.length_m = g.direct_length_m = direct_length(c, rx);
    g.departure = g.arrival = k;
}

void reflection_through_walls(const Context& c, const Vec3& rx, const Vec3& spec, std::uint32_t triangle, const Vec3& n,
                              std::vector<PathGeometry>& out) {
    const int budget = c.transmission->max_transmissions;
    thread_local std::vector<Crossing> rx_leg, src_leg;
    // Receiver leg, rx → specular point, stopping 10·surface_offset_m short of the surface (its coplanar neighbours).
    const Vec3 to_spec = spec - rx;
    const double leg = norm(to_spec);
    const double eps = surface_offset_m(spec);
    if (leg <= 10 * eps) return;
    const Vec3 d_rx = to_spec / leg;
    if (!walk_leg(c, rx, d_rx, surface_offset_m(rx), leg - 10 * eps, budget, rx_leg)) return;
    // Source leg, from off the surface on its lit side towards the source (as the plain check).
    const Vec3 origin = spec + n * eps;
    Vec3 d_src = c.u;
    double t_max = kInf;
    if (!c.plane) {
        const Vec3 d = c.source.position - origin;
        const double len = norm(d);
        t_max = len - surface_offset_m(c.source.position);
        if (t_max <= 0) return;
        d_src = d / len;
    }
    if (!walk_leg(c, origin, d_src, 0.0, t_max, budget - int(rx_leg.size()), src_leg)) return;
    if (rx_leg.empty() && src_leg.empty()) return;   // the plain checks failed for another reason (grazing)
    const Vec3 k_in = c.plane ? c.k_i : normalized(spec - c.source.position);
    const Vec3 k_out = -d_rx;
    PathGeometry& g = out.emplace_back();
    g.type = PathType::transmission;
    add_crossings(c, origin, d_src, src_leg, k_in, g);  // walked from the surface: reversed, source first
    add_reflection_interaction(g, c.scene, spec, triangle, k_in, k_out, n);
    add_crossings(c, rx, d_rx, rx_leg, k_out, g);  // walked from rx: reversed, nearest the surface first
    g.length_m = (c.plane ? c.source.range_m - dot(c.u, spec) : norm(spec - c.source.position)) + leg;
    g.direct_length_m = direct_length(c, rx);
    g.departure = k_in;
    g.arrival = k_out;
}

}  // namespace umbra::raytrace::internal

namespace umbra::raytrace {

bool material_transmits(const Material& m) {
    // A slab (P.2040-3 §2.2.1.4) transmits; a half-space (no thickness) and a perfect conductor do not.
    return m.thickness_m > 0 && !m.perfect_conductor && !m.transparent();
}

bool transmission_active(const RayScene& scene, const TraceOptions& options) {
    if (options.max_transmissions <= 0) return false;
    const auto& used = scene.used_materials();
    for (std::size_t m = 0; m < used.size(); ++m)
        if (used[m] && material_transmits(scene.materials()[m])) return true;
    return false;
}

}  // namespace umbra::raytrace
