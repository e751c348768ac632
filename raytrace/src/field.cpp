// Field stage: any PathGeometry → the path's field vector and co/cross amplitudes (tracer.hpp "Stages").
// Polarization (Jones vectors, tracer.hpp), Fresnel reflection (ITU-R P.2040-3 §2.2), slab transmission (§2.2.1.4),
// UTD wedge diffraction
// (Kouyoumjian & Pathak 1974 eq. 19 dyadic; Luebbers 1984 reflection factors), spreading and phase.
#include "umbra/raytrace/field.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "internal/diffraction_series.hpp"
#include "internal/field_vector.hpp"
#include "umbra/base/constants.hpp"
#include "umbra/raytrace/antenna.hpp"
#include "umbra/raytrace/slab.hpp"
#include "umbra/raytrace/scattering.hpp"
#include "umbra/raytrace/utd.hpp"

namespace umbra::raytrace {
namespace {

using internal::Complex;
using internal::Field;
using internal::field_of;
using internal::scaled;

/// Jones vector (a_h, a_v) of a polarization in the ray's (h, v) basis (tracer.hpp).
std::pair<Complex, Complex> jones(Source::Polarization p) {
    const double r = std::sqrt(0.5);
    switch (p) {
        case Source::Polarization::vertical: return {0.0, 1.0};
        case Source::Polarization::horizontal: return {1.0, 0.0};
        case Source::Polarization::slant: return {r, r};
        case Source::Polarization::rhcp: return {r, Complex(0, -r)};
        case Source::Polarization::lhcp: return {r, Complex(0, r)};
    }
    return {0.0, 1.0};
}

std::array<Complex, 3> combine(std::pair<Complex, Complex> j, const Vec3& k) {
    const Vec3 h = horizontal_polarization(k), v = vertical_polarization(k);
    return {j.first * h.x + j.second * v.x, j.first * h.y + j.second * v.y, j.first * h.z + j.second * v.z};
}

/// E_r = Γ_TE (E·e_s) e_s + Γ_TM (E·e_p,i) e_p,r (P.2040-3 §2.2, reference vectors as in materials.hpp).
Field reflect_field(const Field& e, const Vec3& k_in, const Vec3& k_out, const Vec3& n, const FresnelCoefficients& g) {
    Vec3 e_s = cross(k_in, n);
    const double len = norm(e_s);
    if (len < 1e-12) {
        // Normal incidence: any e_s ⟂ n gives the same physical reflection (Γ_TM = −Γ_TE there).
        e_s = normalized(cross(n, std::abs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0}));
    } else {
        e_s = e_s / len;
    }
    const Vec3 e_pi = cross(e_s, k_in);
    const Vec3 e_pr = cross(e_s, k_out);
    return scaled(e_s, g.te * dot(e, e_s)) + scaled(e_pr, g.tm * dot(e, e_pi));
}

/// Straight through a slab: E_t = T_TE (E·e_s) e_s + T_TM (E·e_p) e_p, e_s = k × n / |k × n|, e_p = e_s × k (the
/// reference vectors of slab.hpp; the transmitted wave keeps k, so e_p is the same before and after).
Field transmit_field(const Field& e, const Vec3& k, const Vec3& n, const SlabCoefficients& t) {
    Vec3 e_s = cross(k, n);
    const double len = norm(e_s);
    // Normal incidence: any e_s ⟂ n (T_TE = T_TM there: both depend on Γ², and Γ_TM = −Γ_TE).
    e_s = len < 1e-12 ? normalized(cross(n, std::abs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0})) : e_s / len;
    const Vec3 e_p = cross(e_s, k);
    return scaled(e_s, t.t_te * dot(e, e_s)) + scaled(e_p, t.t_tm * dot(e, e_p));
}

}  // namespace

Vec3 horizontal_polarization(const Vec3& k) {
    const Vec3 h = cross(Vec3{0, 0, 1}, k);
    const double len = norm(h);
    return len > 1e-12 ? h / len : Vec3{0, 1, 0};
}

Vec3 vertical_polarization(const Vec3& k) { return cross(k, horizontal_polarization(k)); }

std::array<Complex, 3> polarization_vector(Source::Polarization p, const Vec3& k) { return combine(jones(p), k); }

std::array<Complex, 3> orthogonal_polarization_vector(Source::Polarization p, const Vec3& k) {
    const auto j = jones(p);
    // (a_h, a_v) ⟂ (−conj(a_v), conj(a_h)) under the Hermitian product; v ↔ h, +45° ↔ −45°, RHCP ↔ LHCP.
    return combine({-std::conj(j.second), std::conj(j.first)}, k);
}

ComplexVec3 transmit_polarization(const Source& source, const Vec3& k_departure) {
    // An antenna pattern (antenna.hpp): F(k), gain and polarization together; none: isotropic, today's model.
    if (source.transmit_antenna) return source.transmit_antenna->transmit_vector(k_departure);
    return polarization_vector(source.polarization, k_departure);
}

ReceivePolarization receive_polarization(const Source& source, const Vec3& k_arrival) {
    // An antenna pattern: J = conj(F(−k)) and its orthogonal partner of the same norm (antenna.hpp).
    if (const auto& a = source.receive_antenna) {
        ReceivePolarization r;
        a->receive_vectors(k_arrival, r.co, r.cross);
        return r;
    }
    const Source::Polarization p = source.receiver_polarization.value_or(source.polarization);
    return {polarization_vector(p, k_arrival), orthogonal_polarization_vector(p, k_arrival)};
}

FieldStage::FieldStage(const Source& source, const std::vector<Material>& materials)
    : m_source(source), m_materials(materials), m_plane(source.kind == Source::Kind::plane_wave) {
    m_lambda = speed_of_light_m_s / source.frequency_hz;
    m_k = 2 * pi / m_lambda;
    if (m_plane) {
        m_k_i = -normalized(source.direction_to_source);   // as the tracer's Context::k_i
        m_transmit_k_i = transmit_polarization(m_source, m_k_i);
        m_receive_k_i = receive_polarization(m_source, m_k_i);
    }
}

namespace {
bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof(Vec3)) == 0; }
}  // namespace

Complex FieldStage::spreading_phase(double length_m) const {
    const double spread = m_plane ? m_source.range_m : length_m;
    const double ref = m_plane ? m_source.range_m : 0.0;
    return std::polar(m_lambda / (4 * pi * spread), -m_k * (length_m - ref));
}

namespace {

/// Diffracted field at distance s along ŝ from the edge point, for the incident field `ei` there along ŝ' (UTD;
/// K-P 1974 eq. 19 edge-fixed dyadic E_d = −D_s (E·β̂₀') β̂₀ − D_h (E·φ̂') φ̂; spreading √(s'/(s(s+s'))), or 1/√s for
/// a plane wave).
Field diffract(const GeometryInteraction& d, const std::vector<Material>& materials, double frequency_hz, double k,
               const Field& ei) {
    const Vec3& s_in_dir = d.k_in;
    const Vec3& s_out_dir = d.k_out;
    const double s_in = d.s_in_m, s_out = d.s_out_m, phi = d.phi, phi_p = d.phi_p;
    const double cb = std::clamp(dot(s_in_dir, d.edge_dir), -1.0, 1.0);
    const double beta0 = std::acos(cb), sb = std::sin(beta0);
    // Astigmatic incidence (a D-D record's second edge): spreading 1/√(s(1 + s/ρ_e)) (K-P 1974, straight edge),
    // distance parameter s·s₂/(s + s₂)·sin²β₀ from the previous edge at s₂ (diffraction_series.hpp); otherwise the
    // spherical (or plane) wave of s'.
    const double L = d.astigmatic ? s_out * sb * sb / (1 + s_out * d.curvature_1)
                     : std::isinf(s_in) ? s_out * sb * sb
                                        : s_out * s_in * sb * sb / (s_out + s_in);
    // Luebbers (1984): R_0 on the face the incident ray lights, at its angle φ' from that face, and R_n on the face
    // the diffracted ray leaves, at its angle nπ − φ from it — in the frame where the incident ray lies nearer face 0
    // than the diffracted ray (φ' ≤ φ). When the mesh's frame has it the other way (φ' > φ: the mirror-image
    // handedness), the faces swap roles: relabelled (φ → nπ − φ, φ' → nπ − φ'), face 0's reflection-boundary term
    // gets face 0's factor at the diffracted ray's angle φ and face n's term face n's factor at the incident ray's
    // angle nπ − φ'. The choice depends on the physical geometry only (not on which face the mesh calls 0), so a
    // wedge and its mirror image diffract alike, and swapping source and receiver swaps the roles: reciprocal. At
    // φ = φ' both agree (continuous); a perfect conductor (R = ∓1) is unaffected.
    const bool mirrored = phi_p > phi;
    const double a0 = mirrored ? phi : phi_p, an = mirrored ? d.wedge_n * pi - phi_p : d.wedge_n * pi - phi;
    WedgeFaces wf;
    const double c0 = std::abs(std::sin(a0)) * sb, cn = std::abs(std::sin(an)) * sb;
    const FresnelCoefficients g0 = reflection_coefficients(materials[d.material], frequency_hz, c0);
    const FresnelCoefficients gn = reflection_coefficients(materials[d.material_n], frequency_hz, cn);
    wf.r0_soft = g0.te, wf.r0_hard = g0.tm, wf.rn_soft = gn.te, wf.rn_hard = gn.tm;
    const UtdCoefficients D = utd_wedge(d.wedge_n, k, L, phi, phi_p, beta0, wf);
    // Edge-fixed unit vectors (K-P 1974).
    const Vec3 ph_i = -normalized(cross(d.edge_dir, s_in_dir)), be_i = cross(s_in_dir, ph_i);
    const Vec3 ph_d = normalized(cross(d.edge_dir, s_out_dir)), be_d = cross(s_out_dir, ph_d);
    const double A = d.astigmatic ? 1.0 / std::sqrt(s_out * (1 + s_out * d.curvature_e))
                     : std::isinf(s_in) ? 1.0 / std::sqrt(s_out)
                                        : std::sqrt(s_in / (s_out * (s_out + s_in)));
    const Complex spread = A * std::polar(1.0, -k * s_out);
    return (scaled(be_d, -D.soft * dot(ei, be_i)) + scaled(ph_d, -D.hard * dot(ei, ph_i))) * spread;
}

/// Field scattered by a patch towards the receiver at distance r_s = s_out_m, for the incident field `ei` at the patch
/// (spreading and phase of the incident leg applied): amplitude (S1) — |E_s| = S·√(dS cos θ_i f)·|E_i| / r_s —, the
/// polarization of the micro-facet mirror T = −I + 2 m mᵀ (S7), the phase e^{−jk r_s} of the scattered leg, and the
/// near-field bound (S8) on both legs (the incident one only for a point source: `point`).
Field scatter(const GeometryInteraction& s, const std::vector<Material>& materials, double k, bool point,
              const Field& ei) {
    const double sc = materials[s.material].scattering_coefficient;
    const double factor = scattered_power_factor(s.scatter_model, sc, s.scatter_area_m2, s.k_in, s.k_out, s.normal);
    const Vec3 m = facet_normal(s.k_in, s.k_out);
    const Complex em = dot(ei, m);
    const Field mirrored = scaled(m, 2.0 * em) + ei * Complex(-1.0);   // T·E = −E + 2 (E·m) m
    double spread = std::sqrt(factor / near_field_distance2(s.s_out_m, s.scatter_area_m2));
    if (point) spread *= s.length_before_m / std::sqrt(near_field_distance2(s.length_before_m, s.scatter_area_m2));
    return mirrored * std::polar(spread, -k * s.s_out_m);
}

}  // namespace

Path FieldStage::evaluate(const PathGeometry& geometry) const {
    Path p;
    evaluate(geometry, p);
    return p;
}

void FieldStage::evaluate(const PathGeometry& g, Path& p) const {
    p.type = g.type;
    p.interactions.clear();
    p.interaction = Vec3{};
    p.triangle = 0;
    p.length_m = g.length_m;
    p.excess_delay_s = (g.length_m - g.direct_length_m) / speed_of_light_m_s;
    p.departure = g.departure;
    // Launch, then each interaction in order. The spreading and phase of the legs before the first edge are
    // applied at that edge (its diffracted leg carries its own); without an edge, to the whole path at the end.
    Field e = field_of(m_plane && same_bits(g.departure, m_k_i) ? m_transmit_k_i
                                                                  : transmit_polarization(m_source, g.departure));
    bool spread = false;
    const GeometryInteraction* previous = nullptr;   // the interaction before gi
    Field e_previous_edge;                            // the field incident on `previous` when it is an edge
    for (const GeometryInteraction& gi : g) {
        if (gi.kind == Interaction::Kind::reflection) {
            const Material& mat = m_materials[gi.material];
            FresnelCoefficients gc = reflection_coefficients(mat, m_source.frequency_hz, -dot(gi.k_in, gi.normal));
            if (mat.scattering_coefficient > 0) {
                // A rough surface reflects less specularly: R = √(1 − S²) (S5, Degli-Esposti 2007 §II). Only where
                // S > 0, so that every output without scattering materials keeps its bits.
                const double r = specular_reduction(mat.scattering_coefficient);
                gc.te *= r, gc.tm *= r;
            }
            e = reflect_field(e, gi.k_in, gi.k_out, gi.normal, gc);
        } else if (gi.kind == Interaction::Kind::transmission) {
            // ITU-R P.2040-3 §2.2.1.4 single-layer slab, cos θ = |k·n| (symmetric slab: either side).
            const SlabCoefficients t =
                slab_coefficients(m_materials[gi.material], m_source.frequency_hz, std::abs(dot(gi.k_in, gi.normal)));
            e = transmit_field(e, gi.k_in, gi.normal, t);
        } else if (gi.kind == Interaction::Kind::scattering) {
            // The incident leg's spreading and phase first (as at an edge); the patch then re-radiates (S1).
            if (!spread) e = e * spreading_phase(gi.length_before_m), spread = true;
            e = scatter(gi, m_materials, m_k, !m_plane, e);
        } else if (gi.kind == Interaction::Kind::terrain_profile) {
            // A profile method's excess loss over free space (terrain_profile.hpp); spreading over the whole path.
            e = e * std::pow(10.0, -gi.excess_loss_db / 20);
        } else {
            if (!spread) e = e * spreading_phase(gi.length_before_m), spread = true;
            const Field e_in = e;
            e = diffract(gi, m_materials, m_source.frequency_hz, m_k, e);
            // D-D in the transition zone: the slope term of the previous edge's field (diffraction_series.hpp).
            if (gi.slope && previous && previous->kind == Interaction::Kind::diffraction)
                e = e + internal::slope_diffraction(*previous, gi, m_materials, m_source.frequency_hz, m_k,
                                                    e_previous_edge);
            e_previous_edge = e_in;
        }
        previous = &gi;
        p.interactions.push_back({gi.kind, gi.point, gi.triangle, gi.edge, gi.material});
    }
    if (!spread) e = e * spreading_phase(g.length_m);
    if (g.count > 0) {
        p.interaction = g.interactions[0].point;
        p.triangle = g.interactions[0].triangle;
    }
    p.arrival = g.arrival;
    p.field = {e.x, e.y, e.z};
    const ReceivePolarization rx =
        m_plane && same_bits(g.arrival, m_k_i) ? m_receive_k_i : receive_polarization(m_source, g.arrival);
    p.amplitude = internal::received(rx.co, e);
    p.amplitude_cross = internal::received(rx.cross, e);
}

}  // namespace umbra::raytrace
