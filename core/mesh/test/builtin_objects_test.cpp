#include <gtest/gtest.h>

#include <set>

#include "core/mesh/object_database.h"

namespace vantage {
namespace {

const std::vector<std::string> kDissertationClasses = {
    "apples", "axe",      "bathroomkit", "bigbox",  "bottles",  "broom",       "brush",
    "cups",   "flowerspray", "gastank",  "glasses", "handlebottle", "heavyranch", "pan",
    "pipe",   "shovel",   "spadefork",   "spraybottle", "vases", "watercan",   "wreckbar"};

TEST(BuiltinObjects, HasTheDissertationsClassesAndTheImpactWrench) {
  const ObjectDatabase& db = ObjectDatabase::Builtin();
  for (const auto& name : kDissertationClasses) EXPECT_NE(db.Find(name), nullptr) << name;
  EXPECT_NE(db.Find("impactwrench"), nullptr);
  EXPECT_EQ(db.size(), 22);
}

TEST(BuiltinObjects, EveryModelIsClosedValidAndOfItsStatedSize) {
  for (const ObjectModel& m : ObjectDatabase::Builtin().models()) {
    SCOPED_TRACE(m.name);
    EXPECT_TRUE(m.mesh.Validate().ok());
    EXPECT_TRUE(m.mesh.IsClosed());
    EXPECT_GT(m.mesh.Volume(), 0);
    const Eigen::Vector3d size = m.mesh.Bounds().size_m();
    EXPECT_LT((size - m.stated_size_m).cwiseAbs().maxCoeff(), 0.003)
        << "bounds " << size.transpose() << " vs stated " << m.stated_size_m.transpose();
    // Object frame: footprint centred at the origin, resting on z = 0.
    const Aabb b = m.mesh.Bounds();
    EXPECT_NEAR(b.min_m.z(), 0.0, 1e-6);
    EXPECT_NEAR(b.center_m().x(), 0.0, 1e-6);
    EXPECT_NEAR(b.center_m().y(), 0.0, 1e-6);
    // Real-world sizes: between 3 cm and 1.1 m.
    EXPECT_GT(size.maxCoeff(), 0.03);
    EXPECT_LT(size.maxCoeff(), 1.1);
    EXPECT_GT(m.mass_kg, 0);
    EXPECT_FALSE(m.description.empty());
    EXPECT_GE(m.mesh.triangles.size(), 200u);
  }
}

TEST(BuiltinObjects, AreDeterministic) {
  const auto a = BuildBuiltinObjects();
  const auto b = BuildBuiltinObjects();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].mesh.vertices_m.size(), b[i].mesh.vertices_m.size());
    for (size_t v = 0; v < a[i].mesh.vertices_m.size(); ++v)
      ASSERT_EQ(a[i].mesh.vertices_m[v], b[i].mesh.vertices_m[v]) << a[i].name;
  }
}

TEST(BuiltinObjects, AreDistinctInShape) {
  // No two models have the same bounding box to the centimetre and the same
  // volume to 5%: a cheap check that none is a copy of another.
  const auto& models = ObjectDatabase::Builtin().models();
  for (size_t i = 0; i < models.size(); ++i)
    for (size_t j = i + 1; j < models.size(); ++j) {
      const bool same_box = (models[i].mesh.Bounds().size_m() - models[j].mesh.Bounds().size_m()).cwiseAbs().maxCoeff() < 0.01;
      const double vi = models[i].mesh.Volume(), vj = models[j].mesh.Volume();
      EXPECT_FALSE(same_box && std::abs(vi - vj) < 0.05 * std::max(vi, vj)) << models[i].name << " vs " << models[j].name;
    }
}

TEST(ObjectDatabase, GetUnknownNameListsTheKnownOnes) {
  auto r = ObjectDatabase::Builtin().Get("teapot");
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("watercan"), std::string::npos);
}

TEST(ObjectDatabase, AddRejectsDuplicatesAndBadMeshes) {
  ObjectDatabase db;
  ObjectModel m = *ObjectDatabase::Builtin().Find("pan");
  EXPECT_TRUE(db.Add(m).ok());
  EXPECT_EQ(db.Add(m).code(), StatusCode::kInvalidArgument);
  m.name = "broken";
  m.mesh.vertices_m[0].x() = std::nanf("");
  EXPECT_EQ(db.Add(m).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage
