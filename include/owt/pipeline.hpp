#pragma once
/// Composition of the stages for the owtbuild commands (the app only parses flags).
#include <owt/diagnose.hpp>
#include <owt/io.hpp>
#include <owt/mesh.hpp>
#include <owt/remesh.hpp>
#include <owt/report.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace owt {

/// The `info --json` object of CONTRACT.md for an ingested input and its diagnostics.
nlohmann::json info_to_json(const Ingested& input, const MeshDiagnostics& d);
/// The human-readable `info` text.
std::string info_to_text(const Ingested& input, const MeshDiagnostics& d);

/// Ingest as a reported stage ("ingest"): counts, warnings (also logged), timing.
Ingested ingest_stage(const std::string& input, const IngestParams& params, RunReport& report);

/// Remesh as a reported stage ("remesh"): the counts of RemeshResult, warnings, timing.
SurfaceMesh remesh_stage(const TriangleSoup& soup, const RemeshParams& params, RunReport& report);

/// Parses a memory size: bytes, or a number with K/M/G/T suffix (powers of 1024), e.g. "12G".
/// Throws UsageError.
double parse_memory_size(const std::string& text);

}  // namespace owt
