// Face adjacency (owt/adjacency.hpp): vertex -> faces lists (CSR, faces ascending); each face
// then looks, for each of its edges {u, v}, at the faces around u. An edge with exactly two
// half-edges in two different faces joins them. Every face writes only its own three slots, so
// the result does not depend on the order of work or the thread count.
#include <owt/adjacency.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/info.h>

namespace owt {

FaceAdjacency face_adjacency(const TriangleSoup& soup, const std::vector<uint32_t>* weld, int threads) {
  const std::size_t n = soup.num_faces();
  const auto id = [&](uint32_t v) { return weld ? (*weld)[v] : v; };
  std::size_t nv = 0;
  if (weld) {
    for (uint32_t w : *weld) nv = std::max<std::size_t>(nv, std::size_t(w) + 1);
  } else {
    nv = soup.num_vertices();
  }
  std::vector<uint32_t> off(nv + 1, 0);
  for (std::size_t f = 0; f < n; ++f)
    for (int k = 0; k < 3; ++k) ++off[id(soup.triangles[f][k]) + 1];
  for (std::size_t v = 0; v < nv; ++v) off[v + 1] += off[v];
  std::vector<uint32_t> vf(off[nv]);
  {
    std::vector<uint32_t> pos(off.begin(), off.end() - 1);
    for (std::size_t f = 0; f < n; ++f)
      for (int k = 0; k < 3; ++k) vf[pos[id(soup.triangles[f][k])]++] = uint32_t(f);
  }
  FaceAdjacency adj(n);
  tbb::task_arena arena(threads > 0 ? threads : tbb::info::default_concurrency());
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t f = r.begin(); f != r.end(); ++f) {
        adj[f] = {-1, -1, -1};
        const Tri& t = soup.triangles[f];
        for (int k = 0; k < 3; ++k) {
          uint32_t u = id(t[k]), v = id(t[(k + 1) % 3]);
          if (u == v) continue;
          if (u > v) std::swap(u, v);
          int halfedges = 0;
          int32_t other = -1;
          for (uint32_t i = off[u]; i < off[u + 1]; ++i) {
            const uint32_t h = vf[i];
            if (i > off[u] && vf[i - 1] == h) continue;  // a face listed twice (repeated vertex)
            const Tri& th = soup.triangles[h];
            for (int m = 0; m < 3; ++m) {
              const uint32_t a = id(th[m]), b = id(th[(m + 1) % 3]);
              if ((a == u && b == v) || (a == v && b == u)) {
                ++halfedges;
                if (h != f) other = int32_t(h);
              }
            }
          }
          if (halfedges == 2 && other >= 0) adj[f][k] = other;
        }
      }
    });
  });
  return adj;
}

}  // namespace owt
