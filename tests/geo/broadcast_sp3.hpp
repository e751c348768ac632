// The SP3 content the geo tests derive from the broadcast ephemeris (there is no real SP3 file in the data): for each
// GPS satellite the broadcast record nearest noon of 2012-10-31 (brdc3050.12n), evaluated at 15-min steps over the
// day. A single record is a smooth orbit, so the SP3 interpolation can be checked against it exactly.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "umbra/geo/rinex.hpp"
#include "umbra/geo/sp3.hpp"

namespace umbra::geo::test {

constexpr double k_day_start_gps_s = 1712 * 604800.0 + 259200.0;  ///< 2012-10-31T00:00:00 GPS
inline const GpsTime k_noon{1712, 259200.0 + 43200.0};             ///< the records' reference instant

struct BroadcastSp3 {
    RinexNav nav;                              ///< brdc3050.12n as read
    Sp3 sp3;                                   ///< 97 epochs (24 h at 900 s), every PRN with a healthy noon record
    std::vector<const KeplerEphemeris*> record;   ///< per SP3 satellite, the record used (into `nav`)
};

/// Built once per test binary.
inline const BroadcastSp3& broadcast_sp3() {
    static const BroadcastSp3 d = [] {
        BroadcastSp3 b;
        b.nav = read_rinex_nav(std::string(UMBRA_SHARED_DATA_DIR) + "/gnss-2012/brdc3050.12n");
        b.sp3.interval_s = 900.0;
        b.sp3.coordinate_system = "WGS84";
        b.sp3.orbit_type = "BCT";
        b.sp3.agency = "UMBR";
        for (int e = 0; e < 97; ++e) b.sp3.epoch_gps_s.push_back(k_day_start_gps_s + 900.0 * e);
        for (int prn = 1; prn <= 32; ++prn) {
            const KeplerEphemeris* rec = select_ephemeris(b.nav, prn, k_noon);
            if (!rec) continue;
            char id[8];
            std::snprintf(id, sizeof id, "G%02d", prn);
            b.sp3.satellites.push_back(id);
            b.record.push_back(rec);
            std::vector<Vec3> pos;
            for (double s : b.sp3.epoch_gps_s) pos.push_back(kepler_satellite_ecef(*rec, GpsTime{1712, s - 1712 * 604800.0}));
            b.sp3.position_m.push_back(pos);
            b.sp3.valid.emplace_back(pos.size(), 1);
        }
        return b;
    }();
    return d;
}

}  // namespace umbra::geo::test
