// A distributed `umbra run`: the receiver grid cut into tiles (work_units.hpp), the tiles handed out one at a time
// by rank 0 to whichever rank asks first (dynamic balancing), each unit's results committed as a file with the
// manifest of the units done (so that --resume skips them), and rank 0 joining them into the very outputs one
// process writes (receivers.csv, coverage.tif, maps: the same bytes), and a "distributed" section in summary.json
// (per-rank timings, memory, load imbalance). With several tiles the layout is tiled by default: each rank writes the
// GeoTIFF tiles and receivers.csv rows of the units it traced, rank 0 a VRT of the tiles (bit for bit the values of
// coverage.tif, which it does not write) and receivers.csv joined from the pieces (the same bytes). docs/cluster.md.
//
// `umbra run` of a constellation study is cut the same way: receiver tiles, each over every epoch
// (internal/distributed_study.hpp). Every rank builds the whole scene, the certificate on rank 0 only (a
// line-of-sight study may trace each unit against a halo scene cut from it: --halo-scenes; docs/cluster.md,
// "Memory"); a unit's results do not depend on the rank that traced it nor on the others (work_units.hpp, anchors).
// A rank writes each unit beside the next one's trace; rank 0 reads each unit back as it is done.
//
// Order of calls on every rank: construct (first), hooks() into RunOptions::distributed, run_study, finish (last,
// also after an exception). Errors: a rank whose setup or unit fails makes every rank stop at the next agreement
// point; finish() prints the error once (rank 0) and returns the same exit status on every rank.
#pragma once
#include <memory>
#include <stdexcept>
#include <string>

#include "umbra/scenarios/run.hpp"

namespace umbra::mpi { class World; }

namespace umbra::scenarios {

struct DistributedOptions {
    std::string out_dir;        ///< the run's output folder (rank 0 holds it; every rank writes units/ there)
    std::string scenario_path;  ///< hashed into the manifest with the receivers (a changed scenario is refused)
    int tile_cells = 256;       ///< tile side in receiver-grid cells, ≥ 1
    bool tile_cells_given = false;  ///< the user chose it (--tile-size): too large for the memory is an error
    /// The memory budget of one rank [bytes] (--max-memory-per-rank; 0: none): the tile side is cut to fit it
    /// (work_units.hpp, fit_tile_cells), or the run refused with the sizes when nothing fits.
    double max_memory_per_rank_bytes = 0;
    /// --layout single: the single-process layout also for a run of several tiles (rank 0 writes coverage.tif and
    /// receivers.csv from every unit's results). Default: the tiled layout when there are several tiles — each rank
    /// writes its tiles' GeoTIFFs (tiles/) and receivers.csv pieces, rank 0 the VRT and the joined receivers.csv.
    bool single_layout = false;
    /// --halo-scenes (line-of-sight constellation studies only, else InputError): each unit is traced against the
    /// triangles within its tile grown by the shadow halo, (highest vertex − lowest receiver of the unit) ÷
    /// tan(lowest satellite elevation) + 1 m, in an Embree scene of its own — the same results (docs/cluster.md,
    /// "Memory"). The rank still builds the whole scene first (no windowed reads yet).
    bool halo_scenes = false;
    bool resume = false;        ///< skip the units the folder's units/manifest.json lists as done
    bool quiet = false;         ///< no progress on stderr
};

/// Thrown by the hooks on a rank that stops because another rank failed (its error is printed by finish()).
class JobStopped : public std::runtime_error {
public:
    JobStopped() : std::runtime_error("the job was stopped by an error on another rank") {}
};

class DistributedRun {
public:
    /// `world` must outlive this object. Throws InputError for tile_cells < 1.
    DistributedRun(const mpi::World& world, DistributedOptions options);
    ~DistributedRun();
    DistributedRun(const DistributedRun&) = delete;
    DistributedRun& operator=(const DistributedRun&) = delete;

    /// The hooks for RunOptions::distributed (writes_outputs is false on ranks other than 0).
    DistributedHooks hooks();

    /// Ends the run on this rank: `code` its exit status so far, `message` its error ("error: …", "" for none).
    /// Every rank calls it once. Returns the job's exit status, the same on every rank: that of the lowest rank
    /// with an error, else the largest status; rank 0 prints that error once on stderr.
    int finish(int code, const std::string& message);

private:
    struct State;
    std::unique_ptr<State> m;
};

}  // namespace umbra::scenarios
