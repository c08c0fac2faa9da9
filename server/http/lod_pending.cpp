// Placeholder for the .lod v1 implementation being written on branch main (codec/src/lod_file.cpp,
// lod_dataset.cpp): links the server until that lands; CMake drops this file once it exists.
#include <stdexcept>

#include "lodglobe/lod_dataset.hpp"

namespace lodglobe {

LodDataset LodDataset::open(const std::string& path) { throw InputError(path + ": .lod v1 reading is not implemented yet"); }
size_t LodFile::chunk_of_record(uint64_t) const { throw std::logic_error("not implemented"); }
ScalarMesh LodDataset::mesh_at(uint64_t) const { throw std::logic_error("not implemented"); }
uint64_t LodDataset::vertices_for_error(double) const { throw std::logic_error("not implemented"); }
uint32_t crc32c(const void*, size_t, uint32_t) { throw std::logic_error("not implemented"); }

}  // namespace lodglobe
