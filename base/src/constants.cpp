#include "umbra/base/constants.hpp"

#include <algorithm>
#include <cmath>

namespace umbra {

double power_db(double power) { return power > 0 ? std::max(no_path_db, 10 * std::log10(power)) : no_path_db; }

}  // namespace umbra
