// Library comparison for the simplify stage (docs/simplify.md): on the same dense mesh,
//  1. owt::simplify (OpenMesh Decimater, quadric priority + hard distance / angle / normal /
//     crease bounds), with its bound;
//  2. CGAL Surface_mesh_simplification, Garland-Heckbert plane policies with the bounded normal
//     change filter, stopped at the face count of 1 (same size, compare error);
//  3. the same CGAL policies with the Polyhedral_envelope_filter at the same bound (bounded
//     error one way, compare size), unless --no-envelope.
// Prints wall time, faces and the both-way sampled distance (max / RMS) of each.
//   bench_simplify_libs dense.ply [max_error=0.025] [threads=2] [--no-envelope]
//   bench_simplify_libs --distance dense.ply other.ply   (both-way distance only)
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/mesh.hpp>
#include <owt/simplify.hpp>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_filter.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Polyhedral_envelope_filter.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using CMesh = CGAL::Surface_mesh<K::Point_3>;
namespace SMS = CGAL::Surface_mesh_simplification;

CMesh to_cgal(const owt::TriangleSoup& s) {
  CMesh m;
  std::vector<CMesh::Vertex_index> v;
  v.reserve(s.positions.size());
  for (const auto& p : s.positions) v.push_back(m.add_vertex(K::Point_3(p.x, p.y, p.z)));
  for (const auto& t : s.triangles) m.add_face(v[t[0]], v[t[1]], v[t[2]]);
  return m;
}

owt::TriangleSoup from_cgal(const CMesh& m) {
  owt::TriangleSoup s;
  std::vector<uint32_t> id(m.num_vertices() + m.number_of_removed_vertices(), 0);
  for (auto v : m.vertices()) {
    id[v] = uint32_t(s.positions.size());
    const auto& p = m.point(v);
    s.positions.push_back({p.x(), p.y(), p.z()});
  }
  for (auto f : m.faces()) {
    owt::Tri t{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(m.halfedge(f), m)) t[k++] = id[v];
    s.triangles.push_back(t);
  }
  return s;
}

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

void report(const char* name, double seconds, const owt::TriangleSoup& dense, const owt::TriangleSoup& out, int threads) {
  owt::DistanceParams dp;
  dp.samples_per_m2 = 50;
  dp.threads = threads;
  const owt::SymmetricDistance d = owt::symmetric_distance(dense, out, dp);
  std::printf("%-44s %8.2f s %9zu faces  dense->out max %.4f  out->dense max %.4f  rms %.5f m\n", name, seconds,
              out.triangles.size(), d.a_to_b.max, d.b_to_a.max, d.both.rms);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "--distance") == 0) {  // both-way distance of two meshes
    owt::IngestParams ip;
    const owt::TriangleSoup a = owt::read_input(argv[2], ip).soup, b = owt::read_input(argv[3], ip).soup;
    report(argv[3], 0.0, a, b, 2);
    return 0;
  }
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_simplify_libs dense.ply [max_error] [threads] [--no-envelope]\n");
    return 1;
  }
  const double eps = argc > 2 ? std::stod(argv[2]) : 0.025;
  const int threads = argc > 3 ? std::stoi(argv[3]) : 2;
  const bool envelope = !(argc > 4 && std::strcmp(argv[4], "--no-envelope") == 0);
  owt::IngestParams ip;
  const owt::TriangleSoup dense = owt::read_input(argv[1], ip).soup;
  std::printf("dense: %zu faces, bound %.4f m, threads %d\n", dense.triangles.size(), eps, threads);

  owt::SimplifyParams p;
  p.max_error = eps;
  p.threads = threads;
  double t0 = now();
  owt::SimplifyResult r = owt::simplify(dense, p);
  const double t_owt = now() - t0;
  const owt::TriangleSoup ours = owt::soup_from_mesh(r.mesh);
  report("owt::simplify (OpenMesh Decimater, bounded)", t_owt, dense, ours, threads);
  p.threads = 1;
  t0 = now();
  owt::SimplifyResult r1 = owt::simplify(dense, p);
  report("owt::simplify, 1 thread", now() - t0, dense, owt::soup_from_mesh(r1.mesh), threads);

  {
    CMesh m = to_cgal(dense);
    t0 = now();
    SMS::GarlandHeckbert_plane_policies<CMesh, K> gh(m);
    SMS::Count_stop_predicate<CMesh> stop(std::size_t(1.5 * double(ours.triangles.size())));
    SMS::Bounded_normal_change_filter<> filter;
    SMS::edge_collapse(m, stop, CGAL::parameters::get_cost(gh.get_cost()).get_placement(gh.get_placement()).filter(filter));
    const double t = now() - t0;
    m.collect_garbage();
    report("CGAL GH plane + normal filter, same faces", t, dense, from_cgal(m), threads);
  }
  if (envelope) {
    CMesh m = to_cgal(dense);
    t0 = now();
    SMS::GarlandHeckbert_plane_policies<CMesh, K> gh(m);
    SMS::Count_stop_predicate<CMesh> stop(0);
    SMS::Bounded_normal_change_filter<> nf;
    SMS::Polyhedral_envelope_filter<K, SMS::Bounded_normal_change_filter<>> filter(eps, nf);
    SMS::edge_collapse(m, stop, CGAL::parameters::get_cost(gh.get_cost()).get_placement(gh.get_placement()).filter(filter));
    const double t = now() - t0;
    m.collect_garbage();
    report("CGAL GH plane + envelope filter (bounded)", t, dense, from_cgal(m), threads);
  }
  return 0;
}
