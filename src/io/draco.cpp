// KHR_draco_mesh_compression decoding through libdraco (Debian libdraco-dev).
#include "io/draco.hpp"

#include <owt/error.hpp>

#include <draco/compression/decode.h>
#include <draco/core/decoder_buffer.h>

namespace owt {

DracoPrimitive decode_draco_mesh(const uint8_t* data, std::size_t size, const std::vector<int>& ids,
                                 std::size_t max_elements, const std::string& file, const std::string& what) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);
  auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
  if (!type.ok()) throw InputError(file, what + ": not Draco data (" + type.status().error_msg_string() + ")");
  if (type.value() != draco::TRIANGULAR_MESH) throw InputError(file, what + ": Draco data is not a triangle mesh");
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) throw InputError(file, what + ": Draco decoding failed (" + decoded.status().error_msg_string() + ")");
  const draco::Mesh& mesh = *decoded.value();
  if (mesh.num_points() > max_elements || mesh.num_faces() > max_elements)
    throw InputError(file, what + ": Draco mesh of " + std::to_string(mesh.num_faces()) + " faces and " +
                               std::to_string(mesh.num_points()) + " points exceeds the size budget (refused)");
  DracoPrimitive out;
  out.num_points = mesh.num_points();
  out.indices.reserve(std::size_t(mesh.num_faces()) * 3);
  for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = mesh.face(f)[k].value();
      if (v >= out.num_points) throw InputError(file, what + ": Draco face index out of range");
      out.indices.push_back(v);
    }
  for (int id : ids) {
    if (id < 0) throw InputError(file, what + ": negative Draco attribute id");
    const draco::PointAttribute* att = mesh.GetAttributeByUniqueId(static_cast<uint32_t>(id));
    if (!att) throw InputError(file, what + ": Draco attribute " + std::to_string(id) + " not found");
    const int nc = att->num_components();
    if (nc < 1 || nc > 4) throw InputError(file, what + ": Draco attribute " + std::to_string(id) + " has " + std::to_string(nc) + " components");
    std::vector<float> vals(out.num_points * std::size_t(nc));
    for (draco::PointIndex p(0); p < mesh.num_points(); ++p) {
      const draco::AttributeValueIndex ai = att->mapped_index(p);
      if (ai.value() >= att->size() || !att->ConvertValue<float>(ai, static_cast<int8_t>(nc), &vals[std::size_t(p.value()) * nc]))
        throw InputError(file, what + ": Draco attribute " + std::to_string(id) + " cannot be read as numbers");
    }
    out.values[id] = std::move(vals);
    out.components[id] = nc;
  }
  return out;
}

}  // namespace owt
