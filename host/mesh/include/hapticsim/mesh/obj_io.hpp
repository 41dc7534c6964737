// Wavefront OBJ input (through tinyobjloader) and output. Only geometry: "v" and "f" records; normals,
// texture coordinates and materials in a file are ignored. All shapes/groups of a file form one surface.
#pragma once

#include <filesystem>
#include <string>

#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

// Reads the vertices and faces (polygons are split into fans, as in triangles_from_delimited()).
// Throws MeshError (kFileError naming the file and tinyobjloader's message, or kBadDelimitedIndex /
// kIndexOutOfRange for bad face records) on failure. O(file size).
[[nodiscard]] Surface read_obj(const std::filesystem::path& file);
// The same from text; `name` is used in messages.
[[nodiscard]] Surface parse_obj(const std::string& text, const std::string& name);

// Writes the current positions and faces of a mesh (1-based "f a b c" records, 17 significant digits).
// read_obj gives back the faces exactly and the coordinates within a few ulp (tinyobjloader's number
// parser is not correctly rounded). Throws MeshError(kFileError) when the file cannot be written.
void write_obj(const std::filesystem::path& file, const Mesh& m);
void write_obj(const std::filesystem::path& file, const Surface& s);
[[nodiscard]] std::string to_obj_text(const Surface& s);

}  // namespace hapticsim::mesh
