// The field stage and the accumulation stage of the tracer (tracer.hpp "Stages"): PathGeometry → Path → receiver.
// Neither needs Embree or a RayScene: the source, the materials and the records are all they read.
#pragma once
#include <array>
#include <complex>
#include <vector>

#include "umbra/raytrace/materials.hpp"
#include "umbra/raytrace/path_geometry.hpp"
#include "umbra/raytrace/tracer.hpp"

namespace umbra::raytrace {

using ComplexVec3 = std::array<std::complex<double>, 3>;

/// The transmitted field's unit complex polarization along a departing ray of unit propagation direction
/// `k_departure` (tracer.hpp "Polarization"; isotropic unit gain). The only place the transmit side is modelled:
/// antenna patterns and orientations plug in here.
ComplexVec3 transmit_polarization(const Source& source, const Vec3& k_departure);

/// The receiving antenna along an arriving ray of unit propagation direction `k_arrival`: the wave it is matched to
/// (co) and the orthogonal one (cross); the voltages are conj(co)·E and conj(cross)·E. The only place the receive
/// side is modelled.
struct ReceivePolarization {
    ComplexVec3 co, cross;
};
ReceivePolarization receive_polarization(const Source& source, const Vec3& k_arrival);

/// Turns any PathGeometry into a Path: the field launched along the departure, carried through the interactions in
/// order (Fresnel reflection, P.2040-3 §2.2, reduced by √(1 − S²) where S > 0; slab transmission, §2.2.1.4:
/// E_t = T_TE (E·e_s) e_s + T_TM (E·e_p) e_p with the path's length unchanged; UTD wedge diffraction, K-P 1974 with
/// Luebbers 1984; diffuse scattering off a patch, scattering.hpp (S1) with (S7)), spreading and
/// phase λ/(4πD)·e^{−jk(L − L_ref)} applied to the legs up to the first edge (or the whole path without an edge),
/// each edge then carrying the spreading of its diffracted leg; then the received co/cross amplitudes.
class FieldStage {
public:
    /// `materials`: what GeometryInteraction::material indexes (RayScene::materials()); referenced, must outlive
    /// the stage. The source is taken as trace() has validated it (frequency > 0; plane wave: range_m > 0).
    FieldStage(const Source& source, const std::vector<Material>& materials);

    /// The path of one geometry (type, points, lengths, delays, field, amplitudes). Throws InputError when a
    /// material is not defined at the source frequency.
    Path evaluate(const PathGeometry& geometry) const;
    /// Same, into `out` (its interaction list's storage reused).
    void evaluate(const PathGeometry& geometry, Path& out) const;

    /// λ/(4π·D)·e^{−jk(L − L_ref)} of a path of (plane wave: relative) length L: D = L, L_ref = 0 for a point
    /// source, D = L_ref = range_m for a plane wave.
    std::complex<double> spreading_phase(double length_m) const;

    const Source& source() const { return m_source; }
    double wavelength_m() const { return m_lambda; }
    double wavenumber() const { return m_k; }

private:
    Source m_source;
    const std::vector<Material>& m_materials;
    bool m_plane = true;
    double m_lambda = 0, m_k = 0;
    /// Plane wave: every LOS and first-order path departs along k_i = −normalized(direction_to_source), and every
    /// LOS path arrives along it; their polarization vectors are computed once (the same functions, the same bits).
    Vec3 m_k_i{};
    ComplexVec3 m_transmit_k_i{};
    ReceivePolarization m_receive_k_i{};
};

/// Accumulation stage: coherent co/cross sums, path gain, power (EIRP + gain), RMS delay spread (power-weighted,
/// co + cross per path), strongest path, n_paths, from r.paths. With `keep_paths` false the list is released.
void accumulate(const Source& source, bool keep_paths, ReceiverResult& r);

/// Accumulation of a receiver whose only path is a LOS path, without building it (LOS-only coverage):
/// `free_space_db` the Friis gain of the path, `co_match_db`, `cross_match_db` the antennas' polarization match
/// (los_polarization_match_db). Sets n_paths, the gains and the power (r.los is the caller's).
void accumulate_los_only(const Source& source, double free_space_db, double co_match_db, double cross_match_db,
                         ReceiverResult& r);
/// The gain of that lone LOS path: max(no_path_db, free_space_db + match_db).
double los_only_gain_db(double free_space_db, double match_db);

/// Polarization match |conj(co)·p_tx|², |conj(cross)·p_tx|² in dB of a LOS ray (the same for every LOS ray while the
/// antennas are isotropic: evaluated along +x).
void los_polarization_match_db(const Source& source, double& co_db, double& cross_db);
/// Same, along the LOS ray of unit propagation direction `k` (source → receiver): with antenna patterns
/// (Source::transmit_antenna, receive_antenna) the match holds both gains and depends on the direction.
void los_polarization_match_db(const Source& source, const Vec3& k, double& co_db, double& cross_db);
/// True when the source has a transmit or a receive antenna pattern (antenna.hpp): LOS matches depend on the ray.
inline bool has_antennas(const Source& source) { return source.transmit_antenna || source.receive_antenna; }

}  // namespace umbra::raytrace
