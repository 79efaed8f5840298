#pragma once
/// Checks a command makes before its first stage (locations) and between stages (inputs that
/// cannot give a result), each failing with one line that names the path the user gave.
#include <owt/segment.hpp>
#include <owt/vec.hpp>

#include <cstddef>
#include <string>

namespace owt {

/// `path` exists and is a readable regular file or folder (an input that may be either: a
/// production folder, metadata.xml, a mesh file). `what` names the role ("input", "--source").
/// Throws InputError("<what> <path>: <reason>").
void check_input_location(const std::string& path, const std::string& what);

/// The remeshed surface has faces; else InputError naming `input`: all faces degenerate, or
/// the voxel (`voxel` m) too coarse for the input.
void check_remeshed(std::size_t faces, const std::string& input, double voxel);

/// The bare earth's grid overlaps the mesh's footprint (xy); else InputError naming `path`
/// with both extents (a bare earth of another site, or in another frame).
void check_bare_earth_overlap(const BareEarth& bare_earth, const Box3& mesh, const std::string& path);

/// The texture source's box comes within `margin` m of the mesh's box; else InputError naming
/// `path` with both boxes (nothing could be baked from it).
void check_source_overlap(const Box3& source, const Box3& mesh, double margin, const std::string& path);

}  // namespace owt
