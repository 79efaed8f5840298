#pragma once
/// The single-stage commands of owtbuild (remesh, simplify, segment, texture) as library calls:
/// each checks its paths, reads its input, runs its one stage and writes its output. The `run`
/// composition of every stage is owt/run.hpp; the command line only maps flags to these.
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>
#include <owt/simplify.hpp>
#include <owt/texture.hpp>

#include <string>

namespace owt {

/// `remesh`: ingests `input` (production folder, metadata.xml or mesh file; cropped to
/// `ingest.aoi`), remeshes it with `params` and writes the remeshed mesh as the PLY `output`.
/// Throws InputError for an unreadable input or an empty remesh (check_remeshed), UsageError
/// for bad parameters or an unwritable output.
void remesh_to_ply(const std::string& input, const std::string& output, const IngestParams& ingest,
                   const RemeshParams& params);

/// `simplify`: reads the manifold mesh `input`, simplifies it with `params` (max_error 0 =
/// half of params.voxel_size) and writes the PLY `output`. Throws InputError for an unreadable
/// or non-manifold input, UsageError for bad parameters.
void simplify_to_ply(const std::string& input, const std::string& output, const SimplifyParams& params);

/// `segment`: reads the remeshed mesh `input`, segments it (with the bare-earth mesh or DEM
/// `bare_earth`, empty = estimated) and writes the segmented PLY `output` (write_segmented_ply).
/// `threads` as in the stage parameters (0 = all cores). Throws InputError / UsageError.
void segment_to_ply(const std::string& input, const std::string& output, const std::string& bare_earth,
                    const SegmentParams& params, int threads);

/// `texture`: textures the mesh `input` from the textured `source` (production folder or mesh
/// file, ingested with `source_ingest`) and writes `<out_dir>/textured.obj/.mtl/_atlas*.png` and
/// `textured.glb` through an OutputDir (`overwrite` as there). Throws InputError when the source
/// does not overlap the mesh, UsageError for bad parameters or an unusable output folder.
void texture_to_folder(const std::string& input, const std::string& source, const std::string& out_dir,
                       bool overwrite, const IngestParams& source_ingest, const TextureParams& params, int threads);

}  // namespace owt
