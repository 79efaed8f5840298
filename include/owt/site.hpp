#pragma once
/// Whole capture sites (docs/sites.md): a plan of square processing tiles with a halo, one
/// `run` per tile keeping only the buildings it owns, a merge into one site output, and a
/// cron-safe, resumable batch over many sites on the local machine or on Slurm.
///
/// Ownership rule: a building belongs to the processing tile whose own square (half-open,
/// [x0, x1) x [y0, y1)) holds its footprint centre (the centre of the XY bounding box of the
/// building's faces in the segmentation). A tile processes its square plus the halo and keeps
/// only the buildings it owns; the halo must exceed the largest building half-size.
#include <owt/run.hpp>
#include <owt/segment.hpp>
#include <owt/soup.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace owt {

using Rect = std::array<double, 4>;  ///< xmin, ymin, xmax, ymax (local frame, metres)

/// One file of the production the plan read, with what makes it cheap to tell it changed.
struct PlanSourceFile {
  std::string path;        ///< relative to the input (the input itself for a mesh file)
  std::uintmax_t size = 0;
  int64_t mtime_ns = 0;
  Rect bbox{};             ///< XY bounding box of its vertices (OBJ `v` lines / the mesh)
};

struct PlanTile {
  int index = 0, ix = 0, iy = 0;
  Rect own{};   ///< the square whose buildings this tile keeps
  Rect aoi{};   ///< own square grown by the halo: what the tile reads
  double halo = 0;
};

struct SitePlan {
  std::string input;       ///< absolute path of the production / mesh
  std::string kind;        ///< "production" or "mesh"
  Rect bbox{};             ///< XY extent of all vertices
  double tile = 0, halo = 0;
  double voxel = 0.05;     ///< voxel the tile size was chosen for
  double memory_budget = 0;  ///< bytes per tile process the tile size was chosen for
  std::vector<PlanSourceFile> files;
  std::vector<PlanTile> tiles;  ///< row-major over the grid, only tiles whose square meets data
  nlohmann::json to_json() const;
  static SitePlan from_json(const nlohmann::json& j, const std::string& file);  ///< throws InputError
};

struct PlanParams {
  double tile = 0;    ///< processing tile side (m); 0 = from the memory budget
  double halo = 20;   ///< halo (m) on every side; > the largest building half-size
  double voxel = 0.05;
  double memory_budget = 0;  ///< bytes per tile process; 0 = 75 % of physical memory
  /// A previous plan of the same input: files whose size and mtime are unchanged keep their
  /// bbox instead of being scanned again.
  const SitePlan* previous = nullptr;
};

/// Estimated peak bytes of one tile process per m² of its AOI at `voxel` (remesh memory model
/// times the calibrated ratio of whole-run peak to remesh estimate, docs/sites.md).
double tile_bytes_per_m2(double voxel);

/// Plans `input` (a production folder / metadata.xml, or one mesh file): reads only the tile
/// list and the vertex coordinates (production: OBJ `v` lines, no faces parsed). Throws
/// InputError for unreadable input, UsageError for bad parameters.
SitePlan make_plan(const std::string& input, const PlanParams& params);

/// Writes <site_dir>/plan.json (atomically). Returns its path.
std::string write_plan(const SitePlan& plan, const std::string& site_dir);
/// Reads a plan.json. Throws InputError.
SitePlan read_plan(const std::string& path);

/// True when (x, y) lies in the half-open rectangle [r0, r2) x [r1, r3).
inline bool rect_owns(const Rect& r, double x, double y) { return x >= r[0] && x < r[2] && y >= r[1] && y < r[3]; }

/// Footprint centre of every building of `seg` (centre of the XY bbox of its faces).
std::vector<std::array<double, 2>> building_centres(const TriangleSoup& mesh, const Segmentation& seg);

/// Per building of `seg`: 1 when its footprint centre lies in `own`. Buildings that are owned
/// and whose faces come within `edge_margin` of the AOI border (cut by the halo) are appended
/// to `cut` when given.
std::vector<char> owned_buildings(const TriangleSoup& mesh, const Segmentation& seg, const Rect& own,
                                  const std::optional<Rect>& aoi, double edge_margin, std::vector<int>* cut);

/// Runs tile `k` of `plan` with `base` (input, AOI, owned square and output folder set here):
/// the output is written to `<site_dir>/tiles/<k>.owt-tmp` and renamed to `<site_dir>/tiles/<k>`
/// with its manifest.json only when complete, so a killed tile leaves no finished-looking folder.
/// When an owned building reaches the AOI border the halo is doubled (warning) and the tile run
/// again, up to `max_grow` times. Throws like run_pipeline and UsageError for a bad k.
RunOutcome run_plan_tile(const RunParams& base, const SitePlan& plan, int k, const std::string& site_dir,
                         int max_grow = 2);

// ------------------------------------------------------------------------- manifests, locks

/// The owtbuild version string written into manifests.
const char* owtbuild_version();

/// The manifest a finished tile must have to be skipped: input (size + mtime of each production
/// file whose bbox meets the tile AOI, and a hash of the whole file list), the run parameters
/// (without input/output paths), the tile geometry and the owtbuild version.
nlohmann::json tile_manifest(const SitePlan& plan, int k, const nlohmann::json& parameters);

/// True when `<site_dir>/tiles/<k>/manifest.json` exists and equals `expected`.
bool tile_is_current(const std::string& site_dir, int k, const nlohmann::json& expected);

/// An exclusive, non-blocking flock on `<path>` (created). held() is false when another process
/// holds it. Released on destruction (and by the kernel when the process dies).
class SiteLock {
 public:
  explicit SiteLock(const std::string& path);
  ~SiteLock();
  SiteLock(const SiteLock&) = delete;
  SiteLock& operator=(const SiteLock&) = delete;
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

// ------------------------------------------------------------------------- merge

struct MergeResult {
  std::size_t tiles = 0, buildings = 0, ok = 0, fallback = 0, failed = 0;
  std::size_t ground_faces = 0, ground_faces_cut = 0;
};

/// Joins `<site_dir>/tiles/<k>/` of the plan into one site output in `<site_dir>`:
/// buildings/<site id>/ (hard links, copies where linking fails), buildings.city.json (tiles'
/// CityJSON merged, one transform), ground.obj/.mtl/atlases and ground.glb (each tile's
/// non-building textured surface clipped exactly to its own square), report.json (tile reports
/// summed, id map). Site ids: tiles in index order, local ids ascending, numbered from 0.
/// Throws InputError when a tile is missing or unreadable.
MergeResult merge_site(const std::string& site_dir);

/// Clips `soup` (with UVs, materials) to the closed rectangle `r` in XY: triangles inside are
/// kept, triangles crossing an edge are cut there (UVs interpolated), so the pieces of
/// neighbouring squares meet along the edge without gap or overlap. `cut` counts the cut faces.
TriangleSoup clip_soup_to_rect(const TriangleSoup& soup, const Rect& r, std::size_t* cut = nullptr);

// ------------------------------------------------------------------------- batch

struct BatchParams {
  std::string sites_root, out_root;
  std::string scheduler = "local";  ///< "local" or "slurm"
  std::string partition;            ///< slurm: --partition (empty = default)
  double mem_per_tile = 0;          ///< bytes per tile process (0 = plan budget); slurm --mem
  PlanParams plan;
  /// Flags passed to every `owtbuild run … --plan … --tile k` (e.g. {"--voxel", "0.2"}); also
  /// hashed into the manifests.
  std::vector<std::string> run_flags;
  nlohmann::json parameters = nlohmann::json::object();  ///< the run parameters (manifest)
  std::string owtbuild;        ///< path of the owtbuild binary that runs tiles
  int parallel = 0;            ///< local: tile processes at once (0 = from memory budget and cores)
  int threads = 0;             ///< --threads passed to each tile process
  double poll_seconds = 2;     ///< slurm: squeue polling interval
};

/// What batch did with one site. Strings only in batch.json and the log.
enum class SiteStatus {
  done,            ///< planned, tiles run, merged
  skipped_locked,  ///< another batch holds the site's lock
  failed,          ///< a tile or the merge failed, or the site could not be planned
  unchanged,       ///< every tile manifest current and the site already merged
};
/// "done", "skipped_locked", "failed", "unchanged".
const char* to_string(SiteStatus s);

struct SiteSummary {
  std::string site, input, out_dir;
  SiteStatus status = SiteStatus::failed;
  std::size_t tiles = 0, tiles_run = 0, tiles_skipped = 0, tiles_failed = 0, buildings = 0, failed_buildings = 0;
  double seconds = 0;
  std::string message;
  std::string slurm_array_job, slurm_merge_job;
};

struct BatchResult {
  std::vector<SiteSummary> sites;
  int exit_code = 0;  ///< 0 all fine, 3 some buildings/tiles failed, 1 a site could not be done
  nlohmann::json to_json() const;
};

/// Every production below sites_root (folders with metadata.xml; a folder with
/// production/metadata.xml is the site named after the folder): planned, tiles run (skipped
/// when their manifest is current), merged into <out_root>/<site>/, one lock per site
/// (<out_root>/<site>.lock). Writes <out_root>/batch.json. Throws UsageError for bad params.
BatchResult run_batch(const BatchParams& params);

/// The productions below `root` as (site name, input path), sorted by name. Symbolic links to
/// folders are followed; a folder reached twice is listed and entered once (no loop).
std::vector<std::pair<std::string, std::string>> find_productions(const std::string& root);

// ------------------------------------------------------------------------- schedulers

/// One tile command line (argv) for `owtbuild run <input> --plan <plan> --tile <k>`; `k` empty
/// gives the command with a literal "$SLURM_ARRAY_TASK_ID".
std::vector<std::string> tile_command(const BatchParams& params, const std::string& input, const std::string& plan_path,
                                      const std::string& k);

/// Runs the tiles `todo` of a site as child processes, at most `parallel` at once. Returns the
/// exit code per tile (in `todo` order; 1 when the process could not start).
std::vector<int> run_tiles_local(const BatchParams& params, const std::string& input, const std::string& plan_path,
                                 const std::vector<int>& todo, int parallel);

/// Submits the tiles `todo` as one Slurm job array and a merge job depending on it
/// (afterok), waits for both through squeue/sacct, and returns the per-tile exit codes (0 =
/// COMPLETED). `array_job`/`merge_job` receive the job ids. Throws UsageError when sbatch is
/// missing or refuses the job.
std::vector<int> run_tiles_slurm(const BatchParams& params, const std::string& site_dir, const std::string& input,
                                 const std::string& plan_path, const std::vector<int>& todo, std::string* array_job,
                                 std::string* merge_job, int* merge_exit);

/// Runs argv, waits, returns the exit status (128+signal when killed, 127 when not started);
/// stdout is captured into `out` when given.
int run_process(const std::vector<std::string>& argv, std::string* out = nullptr);

}  // namespace owt
