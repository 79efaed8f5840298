#pragma once
/// Composition of the stages for the owtbuild commands (the app only parses flags).
#include <owt/diagnose.hpp>
#include <owt/io.hpp>
#include <owt/mesh.hpp>
#include <owt/lod.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>
#include <owt/simplify.hpp>
#include <owt/texture.hpp>
#include <owt/report.hpp>
#include <owt/source.hpp>
#include <owt/surface.hpp>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>

namespace owt {

/// The `info --json` object of CONTRACT.md for an ingested input and its diagnostics.
nlohmann::json info_to_json(const Ingested& input, const MeshDiagnostics& d);
/// The human-readable `info` text.
std::string info_to_text(const Ingested& input, const MeshDiagnostics& d);

/// Ingest as a reported stage ("ingest"): counts, warnings (also logged), timing.
Ingested ingest_stage(const std::string& input, const IngestParams& params, RunReport& report);

/// Remesh as a reported stage ("remesh"): the counts of RemeshResult, warnings, timing. Returns
/// the surface as an indexed, manifold soup (no halfedge mesh is built).
TriangleSoup remesh_stage(const TriangleSoup& soup, const RemeshParams& params, RunReport& report);

/// Simplification as a reported stage ("simplify", src/pipeline/simplify_stage.cpp): faces
/// before/after, both-way distance dense <-> simplified (max and RMS, sampled), timing.
/// `dense` must be an indexed, oriented 2-manifold (the remesh stage's output).
TriangleSoup simplify_stage(const TriangleSoup& dense, const SimplifyParams& params, RunReport& report);

/// Segmentation as a reported stage ("segment") into surface.segmentation, over the surface's
/// adjacency; `bare_earth_path` empty = estimated. With a `source` (the run's input and its
/// textures) the vegetation rule runs on the source colours (face_vegetation), else it is off.
void segment_stage(Surface& surface, const std::string& bare_earth_path, const SegmentParams& params,
                   RunReport& report, const Source* source = nullptr);

/// Diagnostics of the raw input as a reported stage ("diagnose"): the `info` counts.
void diagnose_stage(const Ingested& input, int threads, RunReport& report);

/// Retexturing as a reported stage ("texture"): atlas + bake of the surface from `source`
/// (charts seeded with its planar segments when it is segmented).
TexturedMesh texture_stage(const Surface& surface, const Source& source, const TextureParams& params,
                           RunReport& report);

/// The artist plane atlas of every building as a reported stage ("plane_atlas"): writes
/// `<dir>/buildings/<id>/planes.png` and `planes.json` through `out` (path mapper of an
/// OutputDir). Returns the number of atlases written.
std::size_t plane_atlas_stage(const Surface& surface, const Source& source,
                              const PlaneAtlasParams& params,
                              const std::function<std::string(const std::string&)>& out, RunReport& report,
                              const std::vector<char>* keep = nullptr);

/// What the low-poly stage produced.
struct LodStageResult {
  std::vector<BuildingModel> models;
  std::size_t ok = 0, partial = 0, fallback = 0, failed = 0;
};

/// Low-poly models as a reported stage ("lod"): stitches every building, validates it (fallback
/// prism or failed with a reason, one building never stops the others), textures each written
/// model by baking from `source`, and writes `buildings/<id>/model.obj/.mtl/_atlas0.png`,
/// `model.glb` (extras: georeference) and `buildings.city.json` through `out`. Per-building
/// status, reason, polygon/face counts and distance to the remeshed building surface go into
/// report.extra["buildings"]. `keep` (per building id, optional): only buildings with a
/// non-zero entry are modelled, written and reported (site tiles, owt/site.hpp).
LodStageResult lod_stage(const Surface& surface, const Source& source,
                         const Georef& georef, const LodParams& params,
                         const TextureParams& texture, const std::string& extras_json,
                         const std::function<std::string(const std::string&)>& out, RunReport& report,
                         const std::vector<char>* keep = nullptr);

/// Parses a memory size: bytes, or a number with K/M/G/T suffix (powers of 1024), e.g. "12G".
/// Throws UsageError.
double parse_memory_size(const std::string& text);

}  // namespace owt
