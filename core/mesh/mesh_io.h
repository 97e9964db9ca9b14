#pragma once
// Mesh files: import through Assimp (OBJ, PLY, STL and whatever else Assimp
// reads), export to PLY, OBJ and STL. Files are in metres unless a scale is
// given (0.001 for millimetre files).

#include <string>

#include "core/common/status.h"
#include "core/mesh/mesh.h"
#include "core/mesh/object_database.h"

namespace vantage {

struct MeshImportOptions {
  double scale = 1.0;            // multiply every coordinate (0.001: file in mm)
  bool place_on_ground = false;  // move into the object-frame convention (PlaceOnGround)
  Status Validate() const;
};

// NOT_FOUND if the file does not exist; DATA_LOSS if it cannot be parsed or
// has no triangles; INVALID_ARGUMENT if a vertex is NaN/Inf. Messages name the file.
Result<TriangleMesh> LoadMesh(const std::string& path, const MeshImportOptions& options = {});

// Format from the extension: .ply (binary little-endian), .obj, .stl (binary).
Status SaveMesh(const TriangleMesh& mesh, const std::string& path);

// A model from a mesh file: the name is the file's stem, the mesh is placed
// on the ground (X_MO records the move from the file's frame), mass from the
// volume at the given density.
Result<ObjectModel> LoadObjectModel(const std::string& path, const MeshImportOptions& options = {},
                                    double density_kg_m3 = 500.0);

// Every supported mesh file directly in `dir`, sorted by name.
Result<ObjectDatabase> LoadObjectDirectory(const std::string& dir, const MeshImportOptions& options = {});

}  // namespace vantage
