#pragma once
// Reading and writing POMDP models in Cassandra's `.pomdp` text format and
// value-function policies in the APPL/SARSOP `.policy` XML format, so models
// can be checked with external solvers (SARSOP's pomdpsol, zmdp) and their
// policies loaded back.
//
// .pomdp (A. Cassandra, "POMDP file format"): a preamble
//   discount: γ   values: reward|cost   states: N|names   actions: ...
//   observations: ...   start: p_0 ... p_{N−1} | uniform | <state> |
//   start include: <states> | start exclude: <states>
// then any number of
//   T: a : s : s' p      T: a : s  <row of |S|>   T: a  <|S|×|S| matrix>|identity|uniform
//   O: a : s' : z p      O: a : s' <row of |Z|>   O: a  <|S|×|Z| matrix>|uniform
//   R: a : s : s' : z r  R: a : s : s' <row of |Z|>  R: a : s <|S|×|Z| matrix>
// where every a, s, s', z is a name, a 0-based index or `*` (all), later
// lines override earlier ones, and `#` starts a comment. Rows "uniform" are
// accepted for T and O too. Our model keeps the expected reward
// R(a,s) = Σ_{s',z} T(s,a,s') O(a,s',z) R(a,s,s',z); `values: cost` negates.
//
// .policy (APPL 0.96 / SARSOP):
//   <?xml version="1.0" encoding="ISO-8859-1"?>
//   <Policy version="0.1" type="value" model="NAME" >
//   <AlphaVector vectorLength="N" numObsValue="1" numVectors="K">
//   <Vector action="A" obsValue="0">v0 v1 ... vN-1 </Vector>
//   ...
//   </AlphaVector> </Policy>
// The reader also takes <SparseVector action="A" obsValue="0"><Entry>i v</Entry>...</SparseVector>,
// attributes in any order and whitespace anywhere.

#include <string>

#include "core/active/pomdp.h"
#include "core/active/pomdp_solver.h"
#include "core/common/status.h"

namespace vantage {

// The model as .pomdp text: `values: reward` (costs are written as negative
// rewards: SARSOP ignores `values: cost`), names where the model has them
// (else counts and indices), the start belief, and only the nonzero T, O and
// R entries, as `T: a : s : s' p`, `O: a : s' : z p`, `R: a : s : * : * r`;
// numbers with 17 significant digits, so parsing gives back the same doubles.
// INVALID_ARGUMENT for a model that fails Validate(), or names that the
// format cannot carry (must match [A-Za-z][A-Za-z0-9_-]*, be unique within
// their kind and not be a keyword of the format).
Result<std::string> FormatPomdp(const PomdpModel& model);
// FormatPomdp written to a file; NOT_FOUND if it cannot be opened for writing.
Status WritePomdpFile(const PomdpModel& model, const std::string& path);

// Parses .pomdp text. The result has its T and O rows sorted by index with
// zero entries dropped, and passes Validate(). INVALID_ARGUMENT naming the
// line ("line 12: ...") for a syntax error, an unknown name, an index out of
// range, a missing preamble item or a wrong number of values; or the
// Validate() message for a model that parses but is not a valid POMDP (e.g. a
// T row that does not sum to 1). Without a start line the start is uniform.
Result<PomdpModel> ParsePomdpString(const std::string& text);
// Reads and parses a file: NOT_FOUND if it cannot be read; DATA_LOSS with the
// path and the parser's message if it does not parse.
Result<PomdpModel> ParsePomdpFile(const std::string& path);

// The policy as .policy XML (17 significant digits). INVALID_ARGUMENT for
// num_states < 1, a vector of the wrong length, a negative action or a
// non-finite value, or a model_name with characters that need XML escaping
// (<, >, &, quotes).
Result<std::string> FormatPolicy(const PomdpPolicy& policy, const std::string& model_name = "vantage");
// FormatPolicy written to a file; NOT_FOUND if it cannot be opened for writing.
Status WritePolicyFile(const PomdpPolicy& policy, const std::string& path,
                       const std::string& model_name = "vantage");

// Parses .policy XML for a model with num_states states. INVALID_ARGUMENT for
// num_states < 1 or a vectorLength other than num_states (a policy of
// another model; the message gives both); DATA_LOSS for malformed XML, a
// missing <AlphaVector>, numObsValue
// other than 1, a numVectors that does not match the vectors found, a vector
// with a missing or bad action, the wrong number of values or an entry index
// out of range.
Result<PomdpPolicy> ParsePolicy(const std::string& text, int num_states);
// Reads and parses a file: NOT_FOUND if it cannot be read; otherwise as ParsePolicy.
Result<PomdpPolicy> ReadPolicyFile(const std::string& path, int num_states);

}  // namespace vantage
