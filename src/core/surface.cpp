// Surface (owt/surface.hpp): the clean mesh with its adjacency built once.
#include <owt/surface.hpp>

namespace owt {

Surface make_surface(TriangleSoup mesh, int threads) {
  Surface s;
  s.mesh = std::move(mesh);
  s.adjacency = face_adjacency(s.mesh, nullptr, threads);
  return s;
}

}  // namespace owt
