// Pre-flight and between-stage checks of the commands (see owt/checks.hpp).
#include <owt/checks.hpp>
#include <owt/error.hpp>
#include <owt/flags.hpp>
#include <owt/io.hpp>

#include <cerrno>
#include <cstring>

#include <sys/stat.h>
#include <unistd.h>

namespace owt {

namespace {
std::string range(double a, double b) { return short_number(a) + ".." + short_number(b); }
std::string box_xy(const Box3& b) { return "x " + range(b.min.x, b.max.x) + ", y " + range(b.min.y, b.max.y); }
std::string box_xyz(const Box3& b) { return box_xy(b) + ", z " + range(b.min.z, b.max.z); }
}  // namespace

void check_input_location(const std::string& path, const std::string& what) {
  const std::string shown = what.empty() ? path : what + " " + path;
  if (path.empty()) throw InputError(what, "empty path");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(shown, std::strerror(errno));
  if (S_ISDIR(st.st_mode)) {
    if (::access(path.c_str(), R_OK | X_OK) != 0) throw InputError(shown, std::string("cannot read: ") + std::strerror(errno));
    return;
  }
  check_input_file(path, what);
}

void check_remeshed(std::size_t faces, const std::string& input, double voxel) {
  if (faces > 0) return;
  throw InputError(input, "no surface left after remeshing at --voxel " + short_number(voxel) +
                              " m (all faces degenerate, or the voxel is too large for the input)");
}

void check_bare_earth_overlap(const BareEarth& be, const Box3& mesh, const std::string& path) {
  if (be.empty() || mesh.empty()) return;
  Box3 g;
  g.extend({be.x0 - be.cell, be.y0 - be.cell, 0});
  g.extend({be.x0 + (be.nx + 1) * be.cell, be.y0 + (be.ny + 1) * be.cell, 0});
  if (g.max.x < mesh.min.x || mesh.max.x < g.min.x || g.max.y < mesh.min.y || mesh.max.y < g.min.y)
    throw InputError(path, "the bare earth does not overlap the mesh (bare earth " + box_xy(g) + "; mesh " +
                               box_xy(mesh) + "; another site, or another frame?)");
}

void check_source_overlap(const Box3& s, const Box3& m, double margin, const std::string& path) {
  if (s.empty() || m.empty()) return;
  const bool apart = s.max.x + margin < m.min.x || m.max.x + margin < s.min.x || s.max.y + margin < m.min.y ||
                     m.max.y + margin < s.min.y || s.max.z + margin < m.min.z || m.max.z + margin < s.min.z;
  if (apart)
    throw InputError(path, "the texture source does not overlap the mesh (source " + box_xyz(s) + "; mesh " +
                               box_xyz(m) + "); nothing could be baked from it");
}

}  // namespace owt
