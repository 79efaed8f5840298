/// The OpenVDB part of remeshing (the only translation unit that includes OpenVDB):
///  1. the band: voxels within (surface_gate + 1) voxels of the centred soup with their exact
///     unsigned distance (BandMethod::exact: make_band, sign.cpp, per 8^3 leaf point-triangle
///     distances inside each face's grown box; BandMethod::openvdb: tools::meshToVolume);
///  2. the band voxels are handed, leaf by leaf, to the sign estimator (sign.cpp); signed values
///     and unsigned distances go into two sparse OpenVDB float grids of the same leaf topology;
///  3. single-sided marching cubes over the signed grid's leaf nodes with the generated tables
///     (mc_table.cpp), ambiguous faces resolved by the asymptotic decider (depends on the face's
///     four values only, so neighbouring cells agree and the output is manifold); vertices are
///     keyed by (edge origin voxel, axis) and shared across cells. A cell polygon is emitted only
///     when the unsigned distance interpolated at each of its crossings is <= surface_gate
///     voxels: the zero set of the sign field is kept only where input surface backs it.
#include "remesh/remesh_internal.hpp"

#include <owt/error.hpp>

#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tree/LeafManager.h>
#include <owt/log.hpp>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <chrono>
#include <cmath>
#include <numeric>

namespace owt::remesh_detail {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct SoupAdapter {
  const CentredSoup& s;
  double inv_h;
  std::size_t polygonCount() const { return s.tris.size(); }
  std::size_t pointCount() const { return s.pos.size(); }
  std::size_t vertexCount(std::size_t) const { return 3; }
  void getIndexSpacePoint(std::size_t n, std::size_t v, openvdb::Vec3d& pos) const {
    const F3& p = s.pos[s.tris[n][v]];
    pos = openvdb::Vec3d(p[0] * inv_h, p[1] * inv_h, p[2] * inv_h);
  }
};

using FloatTree = openvdb::FloatTree;
using Leaf = FloatTree::LeafNodeType;

constexpr int kKeyBits = 20;
constexpr uint64_t kKeyMask = (uint64_t(1) << kKeyBits) - 1;

struct CellOut {
  std::vector<std::array<uint64_t, 3>> tris;
  std::vector<std::pair<uint64_t, Vec3>> verts;
  std::size_t gated = 0;
};

/// The band from openvdb::tools::meshToVolume (UNSIGNED_DISTANCE_FIELD, half-width
/// surface_gate + 1.5 voxels, >= 2): its voxels below `limit`, leaf by leaf.
Band openvdb_band(const CentredSoup& soup, double h, float limit, const RemeshParams& params,
                  RemeshResult& res) {
  auto xform = openvdb::math::Transform::createLinearTransform(h);
  SoupAdapter adapter{soup, 1.0 / h};
  const float width = float(std::max(2.0, params.surface_gate + 1.5));
  openvdb::FloatGrid::Ptr udf = openvdb::tools::meshToVolume<openvdb::FloatGrid>(
      adapter, *xform, width, width, openvdb::tools::UNSIGNED_DISTANCE_FIELD);
  res.band_voxels = udf->activeVoxelCount();
  std::vector<const Leaf*> leaves;
  udf->tree().getNodes(leaves);
  std::sort(leaves.begin(), leaves.end(), [](const Leaf* a, const Leaf* b) { return a->origin() < b->origin(); });
  Band band;
  band.q.block_begin.push_back(0);
  for (const Leaf* leaf : leaves) {
    std::size_t before = band.q.points.size();
    for (auto it = leaf->cbeginValueOn(); it; ++it) {
      if (!(*it < limit)) continue;
      const openvdb::Coord c = it.getCoord();
      band.q.points.push_back({float(c.x() * h), float(c.y() * h), float(c.z() * h)});
      band.q.udf.push_back(*it);
      band.offset.push_back(uint16_t(it.pos()));
    }
    if (band.q.points.size() == before) continue;
    band.leaf_origin.push_back({leaf->origin().x(), leaf->origin().y(), leaf->origin().z()});
    band.q.block_begin.push_back(uint32_t(band.q.points.size()));
  }
  return band;
}

/// The origin of the vertex keys: one leaf below the band's lowest leaf. Throws UsageError when
/// the band spans 2^20 voxels or more along an axis (the key has 20 bits per axis).
openvdb::Coord key_base(const Band& band, double h) {
  openvdb::Coord bmin(INT32_MAX), bmax(INT32_MIN);
  for (const auto& o : band.leaf_origin) {
    bmin = openvdb::Coord::minComponent(bmin, openvdb::Coord(o[0], o[1], o[2]));
    bmax = openvdb::Coord::maxComponent(bmax, openvdb::Coord(o[0] + 7, o[1] + 7, o[2] + 7));
  }
  const openvdb::Coord base = bmin - openvdb::Coord(8);
  const openvdb::Coord ext = bmax - base;
  if (ext.x() >= int(kKeyMask) || ext.y() >= int(kKeyMask) || ext.z() >= int(kKeyMask))
    throw UsageError("remesh: the input spans more than 2^20 voxels along an axis at voxel size " +
                     std::to_string(h) + " m; use a larger --voxel or crop with --aoi");
  return base;
}

/// Puts the band's signed values (where finite) and unsigned distances into the two grids, one
/// leaf per band block in both; returns the signed leaves with at least one active voxel.
std::vector<const Leaf*> fill_grids(const Band& band, const std::vector<float>& value, openvdb::FloatGrid& sg,
                                    openvdb::FloatGrid& udf) {
  const std::size_t nleaves = band.leaf_origin.size();
  std::vector<Leaf*> sleaves(nleaves), uleaves(nleaves);
  for (std::size_t l = 0; l < nleaves; ++l) {
    const auto& o = band.leaf_origin[l];
    sleaves[l] = new Leaf(openvdb::Coord(o[0], o[1], o[2]), 0.f, false);
    uleaves[l] = new Leaf(openvdb::Coord(o[0], o[1], o[2]), 0.f, false);
    sg.tree().addLeaf(sleaves[l]);
    udf.tree().addLeaf(uleaves[l]);
  }
  const auto& bb = band.q.block_begin;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nleaves, 16), [&](const auto& r) {
    for (std::size_t l = r.begin(); l < r.end(); ++l)
      for (std::size_t i = bb[l]; i < bb[l + 1]; ++i) {
        uleaves[l]->setValueOn(band.offset[i], band.q.udf[i]);
        if (std::isfinite(value[i])) sleaves[l]->setValueOn(band.offset[i], value[i]);
      }
  });
  std::vector<const Leaf*> mleaves;
  for (Leaf* l : sleaves)
    if (l->onVoxelCount() > 0) mleaves.push_back(l);
  return mleaves;
}

using Accessor = openvdb::tree::ValueAccessor<const FloatTree>;

/// What every marching-cubes cell needs besides the grids: the key origin, the soup centre, the
/// voxel size and the surface gate in metres.
struct McFrame {
  openvdb::Coord base;
  Vec3 centre;
  double h;
  float gate;
};

/// Marching cubes on the cell whose lowest corner is c0 (signed value v0): its loops become
/// triangles and keyed vertices in `co`, or count as gated when the unsigned distance at one of
/// their crossings exceeds the gate. Cells with a corner outside the signed grid are skipped.
void mc_cell(const openvdb::Coord& c0, float v0, Accessor& sacc, Accessor& uacc, const McFrame& fr, CellOut& co) {
  float v[8], u[8];
  unsigned cc = 0;
  bool ok = true;
  for (int k = 0; k < 8 && ok; ++k) {
    openvdb::Coord ck(c0.x() + (k & 1), c0.y() + ((k >> 1) & 1), c0.z() + ((k >> 2) & 1));
    ok = k == 0 ? (v[0] = v0, true) : sacc.probeValue(ck, v[k]);
    if (v[k] < 0) cc |= 1u << k;
  }
  if (!ok || cc == 0 || cc == 255) return;
  unsigned cb = 0;
  for (int f = 0; f < 6; ++f) {
    const int* fc = kMcFaceCorner[f];
    bool n0 = v[fc[0]] < 0, n1 = v[fc[1]] < 0, n2 = v[fc[2]] < 0, n3 = v[fc[3]] < 0;
    if (n0 == n2 && n1 == n3 && n0 != n1) {
      double a = v[fc[0]], b = v[fc[1]], c = v[fc[2]], d = v[fc[3]];
      double den = a + c - b - d;
      double saddle = den != 0 ? (a * c - b * d) / den : 0.0;
      if (saddle < 0) cb |= 1u << f;
    }
  }
  for (int k = 0; k < 8; ++k) {
    openvdb::Coord ck(c0.x() + (k & 1), c0.y() + ((k >> 1) & 1), c0.z() + ((k >> 2) & 1));
    u[k] = uacc.getValue(ck);
  }
  const McCase& mc = mc_case(cc, cb);
  const double h = fr.h;
  const uint64_t cx = uint64_t(c0.x() - fr.base.x()), cy = uint64_t(c0.y() - fr.base.y()),
                 cz = uint64_t(c0.z() - fr.base.z());
  const uint64_t ckey = ((cx << kKeyBits | cy) << kKeyBits | cz) << 3;
  for (int li = 0; li < mc.nloops; ++li) {
    const McLoop& L = mc.loop[li];
    uint64_t keys[12];
    Vec3 pos[12];
    bool pass = true;
    for (int j = 0; j < L.n; ++j) {
      int e = L.edge[j];
      int a = kMcEdgeCorner[e][0], b = kMcEdgeCorner[e][1], ax = kMcEdgeAxis[e];
      float t = v[a] / (v[a] - v[b]);
      t = std::min(0.999f, std::max(0.001f, t));
      if (u[a] + t * (u[b] - u[a]) > fr.gate) pass = false;
      uint64_t ex = cx + (a & 1), ey = cy + ((a >> 1) & 1), ez = cz + ((a >> 2) & 1);
      keys[j] = (((ex << kKeyBits | ey) << kKeyBits | ez) << 3) | uint64_t(ax);
      double g[3] = {double(c0.x() + (a & 1)), double(c0.y() + ((a >> 1) & 1)), double(c0.z() + ((a >> 2) & 1))};
      g[ax] += t;
      pos[j] = Vec3(fr.centre.x + g[0] * h, fr.centre.y + g[1] * h, fr.centre.z + g[2] * h);
    }
    int ntri = L.apex >= 0 ? L.n - 2 : L.n;
    if (!pass) {
      co.gated += ntri;
      continue;
    }
    for (int j = 0; j < L.n; ++j) co.verts.push_back({keys[j], pos[j]});
    if (L.apex >= 0) {
      for (int j = 1; j + 1 < L.n; ++j)
        co.tris.push_back({keys[L.apex], keys[(L.apex + j) % L.n], keys[(L.apex + j + 1) % L.n]});
    } else {
      Vec3 m{0, 0, 0};
      for (int j = 0; j < L.n; ++j) m += pos[j];
      uint64_t mk = ckey | uint64_t(4 + li);
      co.verts.push_back({mk, m / double(L.n)});
      for (int j = 0; j < L.n; ++j) co.tris.push_back({mk, keys[j], keys[(j + 1) % L.n]});
    }
  }
}

/// Marching cubes over the signed leaves in parallel: per leaf its keyed triangles and its
/// vertices, deduplicated within the leaf (a vertex repeats in up to four cells, mostly of the same leaf).
std::vector<CellOut> march_leaves(const std::vector<const Leaf*>& mleaves, const FloatTree& st, const FloatTree& ut,
                                  const McFrame& fr, Progress& mc_progress) {
  std::vector<CellOut> outs(mleaves.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mleaves.size(), 8), [&](const auto& r) {
    Accessor sacc(st), uacc(ut);
    for (std::size_t l = r.begin(); l < r.end(); ++l)
      for (auto it = mleaves[l]->cbeginValueOn(); it; ++it) mc_cell(it.getCoord(), *it, sacc, uacc, fr, outs[l]);
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      auto& vs = outs[l].verts;
      std::sort(vs.begin(), vs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      vs.erase(std::unique(vs.begin(), vs.end(), [](const auto& a, const auto& b) { return a.first == b.first; }),
               vs.end());
    }
    mc_progress.advance(r.size());
  });
  return outs;
}

/// Shared vertices across leaves: sorts the per-leaf unique vertices by key and renumbers them;
/// each leaf maps its own (sorted) vertices to the global numbers, then its triangles' keys
/// through its small local list. Fills `out`, adds the gated faces to res.faces_gated and frees `outs`.
void weld_leaves(std::vector<CellOut>& outs, McMesh& out, RemeshResult& res) {
  std::vector<std::size_t> toff(outs.size() + 1, 0), voff(outs.size() + 1, 0);
  for (std::size_t i = 0; i < outs.size(); ++i) {
    toff[i + 1] = toff[i] + outs[i].tris.size();
    voff[i + 1] = voff[i] + outs[i].verts.size();
    res.faces_gated += outs[i].gated;
  }
  std::vector<std::pair<uint64_t, Vec3>> verts(voff.back());
  tbb::parallel_for(std::size_t(0), outs.size(), [&](std::size_t i) {
    std::copy(outs[i].verts.begin(), outs[i].verts.end(), verts.begin() + voff[i]);
  });
  tbb::parallel_sort(verts.begin(), verts.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<uint64_t> vkeys;
  vkeys.reserve(verts.size());
  out.positions.reserve(verts.size());
  for (std::size_t i = 0; i < verts.size(); ++i)
    if (i == 0 || verts[i].first != verts[i - 1].first) {
      vkeys.push_back(verts[i].first);
      out.positions.push_back(verts[i].second);
    }
  verts = {};
  out.tris.resize(toff.back());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, outs.size(), 16), [&](const auto& r) {
    std::vector<uint32_t> global;
    std::vector<uint64_t> local;
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const auto& vs = outs[i].verts;
      local.resize(vs.size());
      global.resize(vs.size());
      for (std::size_t j = 0; j < vs.size(); ++j) {
        local[j] = vs[j].first;
        global[j] = uint32_t(std::lower_bound(vkeys.begin(), vkeys.end(), vs[j].first) - vkeys.begin());
      }
      for (std::size_t t = 0; t < outs[i].tris.size(); ++t) {
        Tri& T = out.tris[toff[i] + t];
        for (int k = 0; k < 3; ++k)
          T[k] = global[std::size_t(std::lower_bound(local.begin(), local.end(), outs[i].tris[t][k]) - local.begin())];
      }
      outs[i].tris = {};
      outs[i].verts = {};
    }
  });
}

}  // namespace

McMesh band_sign_mc(const CentredSoup& soup, const RemeshParams& params, RemeshResult& res) {
  McMesh out;
  if (soup.tris.empty()) return out;
  openvdb::initialize();
  const double h = params.voxel_size;
  const float gate = float(params.surface_gate * h);
  const float sign_limit = float((params.surface_gate + 1.0) * h);

  // 1. the band: voxels within (gate + 1) voxels of the soup, with exact unsigned distances.
  auto t0 = Clock::now();
  Band band = params.band == BandMethod::openvdb ? openvdb_band(soup, h, sign_limit, params, res)
                                                 : make_band(soup, h, sign_limit);
  if (params.band == BandMethod::exact) res.band_voxels = band.q.points.size();
  const std::size_t np = band.q.points.size();
  if (np == 0) return out;
  const openvdb::Coord base = key_base(band, h);
  res.seconds_band = since(t0);

  // 2. signs, one block per leaf; the signed field and the unsigned distances go into two
  //    sparse grids of the same leaf topology.
  t0 = Clock::now();
  std::vector<float> value;
  estimate_signs(soup, band.q, h, params, value);
  res.signed_voxels = np;
  openvdb::FloatGrid::Ptr sg = openvdb::FloatGrid::create(0.f);
  openvdb::FloatGrid::Ptr udf = openvdb::FloatGrid::create(0.f);
  const std::vector<const Leaf*> mleaves = fill_grids(band, value, *sg, *udf);
  band = Band();
  value = std::vector<float>();
  res.seconds_sign = since(t0);

  // 3. marching cubes over the signed leaves, then one vertex numbering across leaves.
  t0 = Clock::now();
  Progress mc_progress("remesh: marching cubes", mleaves.size());
  std::vector<CellOut> outs =
      march_leaves(mleaves, sg->tree(), udf->tree(), McFrame{base, soup.centre, h, gate}, mc_progress);
  sg.reset();
  udf.reset();
  release_free_memory();
  weld_leaves(outs, out, res);
  res.seconds_mc = since(t0);
  return out;
}

}  // namespace owt::remesh_detail
