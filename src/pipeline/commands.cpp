// The single-stage commands (remesh, simplify, segment, texture): input checks, read, one stage,
// write (see owt/commands.hpp).
#include <owt/checks.hpp>
#include <owt/commands.hpp>
#include <owt/output.hpp>
#include <owt/pipeline.hpp>

#include <algorithm>
#include <utility>

namespace owt {

void remesh_to_ply(const std::string& input, const std::string& output, const IngestParams& ingest,
                   const RemeshParams& params) {
  check_input_location(input, "input");
  check_output_file(output);
  RunReport report;
  Ingested in = ingest_stage(input, ingest, report);
  const TriangleSoup mesh = remesh_stage(in.soup, params, report);
  check_remeshed(mesh.num_faces(), input, params.voxel_size);
  write_ply(output, mesh);
}

void simplify_to_ply(const std::string& input, const std::string& output, const SimplifyParams& params) {
  RunReport report;
  Ingested in = ingest_stage(input, IngestParams{}, report);
  // The input must be an oriented 2-manifold (mesh_from_soup names what is wrong); the
  // simplifier then reads the soup itself.
  (void)mesh_from_soup(in.soup);
  write_ply(output, simplify_stage(in.soup, params, report));
}

void segment_to_ply(const std::string& input, const std::string& output, const std::string& bare_earth,
                    const SegmentParams& params, int threads) {
  check_input_location(input, "input");
  if (!bare_earth.empty()) check_input_file(bare_earth, "--bare-earth");
  check_output_file(output);
  RunReport report;
  Ingested in = ingest_stage(input, IngestParams{}, report);
  Surface surface = make_surface(std::move(in.soup), threads);
  segment_stage(surface, bare_earth, params, report);
  write_segmented_ply(output, surface.mesh, surface.segmentation);
}

void texture_to_folder(const std::string& input, const std::string& source, const std::string& out_dir,
                       bool overwrite, const IngestParams& source_ingest, const TextureParams& params, int threads) {
  check_input_location(input, "input");
  check_input_location(source, "--source");
  OutputDir out(out_dir, overwrite);
  RunReport report;
  Ingested mesh = ingest_stage(input, IngestParams{}, report);
  Ingested source_input = ingest_stage(source, source_ingest, report);
  check_source_overlap(source_input.soup.bbox(), mesh.soup.bbox(), std::max(1.0, params.ray_distance), source);
  const Source src(std::move(source_input.soup), source_input.georef, threads);
  const Surface surface = make_surface(std::move(mesh.soup), threads);
  TexturedMesh tm = texture_stage(surface, src, params, report);
  write_textured_mesh(tm, out.staging_dir(), "textured");
  out.commit();
}

}  // namespace owt
