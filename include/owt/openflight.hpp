#pragma once
/// OpenFlight (.flt) output through OpenSceneGraph's OpenFlight plug-in (osgdb_openflight):
/// one file per building model and a site file that references them by external reference
/// records. OSG types stay in src/output/openflight.cpp.
#include <owt/soup.hpp>

#include <string>
#include <vector>

namespace owt {

/// Writes `path` (.flt, OpenFlight 16.x as the OSG exporter writes it): one object with one face
/// per triangle of `soup` (local frame, metres, Z up; OpenFlight is Z up too), per-vertex texture
/// coordinates, and a texture palette entry per textured material. A material's texture is
/// referenced by its file name alone; when its file is not beside `path` already it is copied
/// there (PNG/JPEG as it is). Throws InputError for a texture that cannot be read and
/// std::runtime_error when OSG cannot write the file.
void write_openflight(const std::string& path, const TriangleSoup& soup);

/// Writes a site .flt at `path` whose children are external references to `files` (paths
/// relative to the site file's folder, as stored in the file). Throws std::runtime_error when
/// OSG cannot write it.
void write_openflight_site(const std::string& path, const std::vector<std::string>& files);

/// What OSG reads back from an OpenFlight file (external references loaded).
struct OpenFlightCounts {
  std::size_t vertices = 0;          ///< vertices of all primitive sets' index ranges
  std::size_t polygons = 0;          ///< triangles (quads and polygons count once each)
  std::size_t external_refs = 0;     ///< external reference (ProxyNode) children
  std::vector<std::string> textures; ///< file names of the 2D textures, in visit order
};

/// Reads `path` with osgDB::readNodeFile and counts its geometry. Throws InputError when OSG
/// cannot read it.
OpenFlightCounts read_openflight_counts(const std::string& path);

}  // namespace owt
