#pragma once
/// KHR_draco_mesh_compression: decodes one Draco-compressed glTF primitive (libdraco) into
/// plain arrays that the glTF reader reads like any accessor.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace owt {

struct DracoPrimitive {
  std::vector<uint32_t> indices;  ///< 3 per face, into the decoded points
  std::size_t num_points = 0;
  /// Per requested Draco attribute unique id: num_points x components floats (dequantized,
  /// normalized integers mapped to [0, 1] / [-1, 1]) and the component count.
  std::map<int, std::vector<float>> values;
  std::map<int, int> components;
};

/// Decodes the Draco mesh in `data[0, size)` and the attributes with the given unique ids.
/// Throws InputError(file, what + ": ...") when the data is not a valid Draco mesh, an id is
/// missing, or the decoded mesh is larger than `max_elements` points or faces.
DracoPrimitive decode_draco_mesh(const uint8_t* data, std::size_t size, const std::vector<int>& ids,
                                 std::size_t max_elements, const std::string& file, const std::string& what);

}  // namespace owt
