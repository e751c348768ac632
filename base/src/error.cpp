#include "umbra/base/error.hpp"

#include <sstream>

namespace umbra {

void fail_check(const char* expr, const char* file, int line, const std::string& detail) {
    std::ostringstream os;
    os << "internal check failed: " << expr << " at " << file << ":" << line;
    if (!detail.empty()) os << " (" << detail << ")";
    throw InternalError(os.str());
}

}  // namespace umbra
