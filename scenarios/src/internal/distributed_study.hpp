// A constellation study over MPI ranks (distributed.hpp, docs/cluster.md "GNSS studies"): the work units are the
// receiver tiles of `umbra run`, each traced over every epoch of the window; a unit's file holds its receivers'
// per-receiver sums (StudyTally) bit for bit, and rank 0 copies them into the whole study's tally, which then goes
// through the same aggregate and output stages as one process: the same bytes.
//
// Why tiles × all epochs and not epoch blocks: the tally's sums over epochs (pdop_sum, cn0_sum) are floating-point
// sums taken in epoch order; partial sums over epoch blocks added afterwards round differently (addition is not
// associative), so an epoch-block decomposition cannot give one process's bytes without changing the accumulators
// (an exact accumulator, e.g. fixed point, would change the single-process outputs too). Receivers are independent:
// a receiver's sums depend on its own position only (line-of-sight sweeps: one ray per receiver and satellite;
// traced studies: the tracer's candidate grids are kept those of the whole set by the anchors, work_units.hpp).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "internal/study_stages.hpp"
#include "umbra/scenarios/work_units.hpp"

namespace umbra::scenarios::internal {

/// What run_gnss_study hands a distributed study (DistributedHooks::trace_study).
struct StudyTraceRequest {
    const Scenario& scenario;
    const BuiltScene& scene;
    const StudyReceivers& receivers;  ///< every receiver of the study
    const StudySky& sky;
    const StudySource& source;
};

/// The receivers of `unit`, then those of `extra` that are not among them (the anchors of a traced study), as a
/// study's receiver set: positions, names and cells of those receivers; the sweep order is the whole set's order
/// restricted to them; the series receivers are those of `all` among them.
StudyReceivers unit_study_receivers(const StudyReceivers& all, const WorkUnit& unit,
                                    const std::vector<std::size_t>& extra);

/// A unit's file: a header (magic, format, byte order, the run's hash, the unit id, the receiver count, the number
/// of per-system tallies, whether position solutions are summed), every per-receiver column of `tally` for the
/// unit's receivers (the first unit.receivers.size() receivers of `tally`), the series receivers' rows, and the work
/// counters.
std::string encode_study_unit(std::uint64_t run_hash, const WorkUnit& unit, const StudyTally& tally);

/// What a unit file's series rows may name: the study's epochs, and ephemeris indices below `satellites` (one past
/// the largest index of a visible satellite). The output stages index with them, so a corrupted file must stop here.
struct StudyUnitBounds {
    std::size_t epochs = std::size_t(-1);
    std::size_t satellites = std::size_t(-1);
    /// The study's series receivers (ascending, indices of the whole set), when known: only they may have rows, and
    /// each of a unit's has one epoch row per epoch (and one position row per epoch where solutions are summed), in
    /// epoch order, as the tracer writes them. Null: not checked.
    const std::vector<std::size_t>* series = nullptr;
};

/// Copies a unit's file into `whole` (the study's tally, n_rx receivers; sized on the first call from the file's
/// header). Throws InputError naming `file` for a file that is not a study unit file, another run's or unit's, of
/// another layout than the units decoded before, or whose rows name an epoch or satellite outside `bounds`.
void decode_study_unit(const std::string& bytes, const std::string& file, std::uint64_t run_hash,
                       const WorkUnit& unit, std::size_t n_rx, StudyTally& whole, const StudyUnitBounds& bounds = {});

}  // namespace umbra::scenarios::internal
