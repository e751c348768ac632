// Terrain from iso-altitude contours (see slices_terrain.hpp).
