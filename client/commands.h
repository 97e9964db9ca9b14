#pragma once
// Subcommands of the `vantage` CLI. Each Add*Commands registers its
// subcommands on the app; a failing command prints a message to stderr and
// throws CLI::RuntimeError with a non-zero exit code.

#include <CLI/CLI.hpp>
#include <string>

#include "core/common/status.h"
#include "core/mesh/object_database.h"

namespace vantage::cli {

void AddObjectsCommands(CLI::App& app);
void AddSceneCommands(CLI::App& app);  // scene generate, render, demo
void AddRecognitionCommands(CLI::App& app);  // recognize, models (a server's API), train
void AddActiveCommands(CLI::App& app);       // active-demo (the session and recognition servers' APIs)
void AddInteractiveCommands(CLI::App& app);  // interactive-demo (the session server's INTERACTIVE mode)

// Prints "vantage: <message>" and throws CLI::RuntimeError(exit code 1).
[[noreturn]] void Fail(const Status& status);
template <typename T>
T OrFail(Result<T> r) {
  if (!r.ok()) Fail(r.status());
  return std::move(r).value();
}
inline void OrFail(const Status& s) {
  if (!s.ok()) Fail(s);
}

// The built-in database, or the models in `models_dir` when it is not empty.
// `storage` holds a loaded directory database.
const ObjectDatabase& SelectDatabase(const std::string& models_dir, double scale, ObjectDatabase& storage);

}  // namespace vantage::cli
