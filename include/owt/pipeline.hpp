#pragma once
/// Composition of the stages for the owtbuild commands (the app only parses flags).
#include <owt/diagnose.hpp>
#include <owt/io.hpp>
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

}  // namespace owt
