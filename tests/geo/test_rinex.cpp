// geo: RINEX 2 navigation and broadcast positions (filled below).
#include <catch2/catch.hpp>
