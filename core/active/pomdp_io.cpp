#include "core/active/pomdp_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

namespace vantage {
namespace {

// Words with a meaning in the .pomdp grammar; no name may be one of them.
const char* const kKeywords[] = {"discount", "values", "states", "actions", "observations", "start", "include",
                                 "exclude", "T", "O", "R", "uniform", "identity", "reset", "reward", "cost"};

bool IsKeyword(const std::string& word) {
  for (const char* k : kKeywords)
    if (word == k) return true;
  return false;
}

std::string FormatNumber(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

Status WriteText(const std::string& text, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return NotFound("cannot open " + path + " for writing");
  out << text;
  out.flush();
  if (!out) return NotFound("cannot write " + path);
  return Status::Ok();
}

Result<std::string> ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot open " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return NotFound("cannot read " + path);
  return ss.str();
}

// ---------------------------------------------------------------------------
// .pomdp writing

Status CheckNamesForFormat(const std::vector<std::string>& names, const char* what) {
  std::vector<std::string> sorted = names;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
    return InvalidArgument(std::string(what) + " repeat a name");
  for (const std::string& n : names) {
    bool ok = !n.empty() && std::isalpha(static_cast<unsigned char>(n[0])) && !IsKeyword(n);
    for (char c : n) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-');
    if (!ok)
      return InvalidArgument(std::string(what) + " name '" + n +
                             "' cannot be written: names must match [A-Za-z][A-Za-z0-9_-]* and not be a keyword");
  }
  return Status::Ok();
}

std::string NameList(const std::vector<std::string>& names, int count) {
  if (names.empty()) return std::to_string(count);
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : " ") + n;
  return out;
}

std::string Ref(const std::vector<std::string>& names, int i) {
  return names.empty() ? std::to_string(i) : names[i];
}

// ---------------------------------------------------------------------------
// .pomdp parsing

struct Token {
  std::string text;
  int line = 0;
};

std::vector<Token> Tokenize(const std::string& text) {
  std::vector<Token> tokens;
  int line = 1;
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (c == '#') {
      while (i < text.size() && text[i] != '\n') ++i;
    } else if (c == ':') {
      tokens.push_back({":", line});
      ++i;
    } else {
      std::size_t j = i;
      while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j])) && text[j] != ':' &&
             text[j] != '#')
        ++j;
      tokens.push_back({text.substr(i, j - i), line});
      i = j;
    }
  }
  return tokens;
}

bool ParseNumber(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*v);
}

bool ParseIndex(const std::string& s, int* v) {
  if (s.empty() || s.size() > 9) return false;
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  *v = std::atoi(s.c_str());
  return true;
}

// One kind of element (states, actions or observations): count and names.
struct Domain {
  int count = 0;
  std::vector<std::string> names;
  std::unordered_map<std::string, int> by_name;
  const char* what = "";
};

// A reward statement R: a : s : s' : z value, −1 for a wildcard.
struct RewardStatement {
  int a = -1, s = -1, next = -1, z = -1;
  double value = 0.0;
};

// Sets row[index] = p in a row kept sorted by index.
void SetEntry(std::vector<SparseEntry>* row, int index, double p) {
  if (row->empty() || row->back().index < index) {
    row->push_back({index, p});
    return;
  }
  auto it = std::lower_bound(row->begin(), row->end(), index,
                             [](const SparseEntry& e, int i) { return e.index < i; });
  if (it != row->end() && it->index == index)
    it->p = p;
  else
    row->insert(it, {index, p});
}

class PomdpParser {
 public:
  explicit PomdpParser(const std::string& text) : tokens_(Tokenize(text)) {
    states_.what = "state";
    actions_.what = "action";
    observations_.what = "observation";
  }

  Result<PomdpModel> Parse();

 private:
  bool AtEnd() const { return pos_ >= tokens_.size(); }
  int Line() const { return AtEnd() ? (tokens_.empty() ? 1 : tokens_.back().line) : tokens_[pos_].line; }
  Status Error(const std::string& message) const {
    return InvalidArgument("line " + std::to_string(Line()) + ": " + message);
  }
  bool IsColon(std::size_t i) const { return i < tokens_.size() && tokens_[i].text == ":"; }
  // A statement starts at i: a keyword followed by ':' (or start include/exclude).
  bool StatementAt(std::size_t i) const;
  Status ExpectColon();
  // Tokens up to the next statement.
  std::vector<Token> TakeList();
  Status ParseDomain(Domain* d);
  bool Preamble() const { return states_.count > 0 && actions_.count > 0 && observations_.count > 0; }
  // A name, an index or '*' (→ −1) of domain d.
  Status ParseSpec(const Domain& d, int* value);
  Status ParseNumbers(std::size_t n, std::vector<double>* values);
  Status ParseStart(bool include, bool exclude);
  Status ParseTransition();
  Status ParseObservation();
  Status ParseReward();
  // Applies f(i) for i = spec or for all i when spec is a wildcard.
  template <typename F>
  static void ForEach(int spec, int count, F f) {
    if (spec >= 0) {
      f(spec);
    } else {
      for (int i = 0; i < count; ++i) f(i);
    }
  }
  void ComputeRewards(PomdpModel* model) const;

  std::vector<Token> tokens_;
  std::size_t pos_ = 0;
  Domain states_, actions_, observations_;
  double discount_ = -1.0;
  bool cost_ = false;
  std::vector<double> start_;
  std::vector<std::vector<std::vector<SparseEntry>>> t_, o_;
  std::vector<RewardStatement> rewards_;
};

bool PomdpParser::StatementAt(std::size_t i) const {
  if (i >= tokens_.size()) return false;
  const std::string& w = tokens_[i].text;
  if (w == "start" && i + 1 < tokens_.size() &&
      (tokens_[i + 1].text == "include" || tokens_[i + 1].text == "exclude"))
    return true;
  return IsColon(i + 1) && (w == "discount" || w == "values" || w == "states" || w == "actions" ||
                            w == "observations" || w == "start" || w == "T" || w == "O" || w == "R");
}

Status PomdpParser::ExpectColon() {
  if (!IsColon(pos_)) return Error("expected ':'" + (AtEnd() ? std::string() : " before '" + tokens_[pos_].text + "'"));
  ++pos_;
  return Status::Ok();
}

std::vector<Token> PomdpParser::TakeList() {
  std::vector<Token> list;
  while (!AtEnd() && !StatementAt(pos_)) list.push_back(tokens_[pos_++]);
  return list;
}

Status PomdpParser::ParseDomain(Domain* d) {
  if (d->count > 0) return Error(std::string(d->what) + "s declared twice");
  const std::vector<Token> list = TakeList();
  if (list.empty()) return Error(std::string("expected a count or names of ") + d->what + "s");
  int count = 0;
  if (list.size() == 1 && ParseIndex(list[0].text, &count)) {
    if (count < 1) return Error(std::string("the number of ") + d->what + "s must be >= 1");
    d->count = count;
    return Status::Ok();
  }
  for (const Token& t : list) {
    if (!std::isalpha(static_cast<unsigned char>(t.text[0])))
      return InvalidArgument("line " + std::to_string(t.line) + ": bad " + d->what + " name '" + t.text + "'");
    if (!d->by_name.emplace(t.text, static_cast<int>(d->names.size())).second)
      return InvalidArgument("line " + std::to_string(t.line) + ": " + d->what + " name '" + t.text +
                             "' repeated");
    d->names.push_back(t.text);
  }
  d->count = static_cast<int>(d->names.size());
  return Status::Ok();
}

Status PomdpParser::ParseSpec(const Domain& d, int* value) {
  if (AtEnd()) return Error(std::string("expected a ") + d.what);
  const std::string& w = tokens_[pos_].text;
  if (w == "*") {
    *value = -1;
  } else if (ParseIndex(w, value)) {
    if (*value >= d.count)
      return Error(std::string(d.what) + " index " + w + " outside [0, " + std::to_string(d.count) + ")");
  } else {
    const auto it = d.by_name.find(w);
    if (it == d.by_name.end()) return Error(std::string("unknown ") + d.what + " '" + w + "'");
    *value = it->second;
  }
  ++pos_;
  return Status::Ok();
}

Status PomdpParser::ParseNumbers(std::size_t n, std::vector<double>* values) {
  values->clear();
  while (values->size() < n) {
    if (AtEnd() || StatementAt(pos_))
      return Error("expected " + std::to_string(n) + " numbers, found " + std::to_string(values->size()));
    double v = 0.0;
    if (!ParseNumber(tokens_[pos_].text, &v)) return Error("expected a number, got '" + tokens_[pos_].text + "'");
    values->push_back(v);
    ++pos_;
  }
  return Status::Ok();
}

Status PomdpParser::ParseStart(bool include, bool exclude) {
  const int S = states_.count;
  if (include || exclude) {
    std::vector<char> listed(S, 0);
    while (!AtEnd() && !StatementAt(pos_)) {
      int s = 0;
      VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &s));
      ForEach(s, S, [&](int i) { listed[i] = 1; });
    }
    int n = 0;
    for (int s = 0; s < S; ++s) n += (listed[s] != 0) == include ? 1 : 0;
    if (n == 0) return Error("start include/exclude leaves no state");
    start_.assign(S, 0.0);
    for (int s = 0; s < S; ++s)
      if ((listed[s] != 0) == include) start_[s] = 1.0 / n;
    return Status::Ok();
  }
  const std::size_t at = pos_;
  std::vector<Token> list = TakeList();
  if (list.size() == 1 && list[0].text == "uniform") {
    start_.assign(S, 1.0 / S);
    return Status::Ok();
  }
  double v = 0.0;
  if (list.size() == static_cast<std::size_t>(S) && ParseNumber(list[0].text, &v)) {
    pos_ = at;
    return ParseNumbers(S, &start_);
  }
  if (list.size() == 1) {
    pos_ = at;
    int s = 0;
    VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &s));
    if (s < 0) {
      start_.assign(S, 1.0 / S);
    } else {
      start_.assign(S, 0.0);
      start_[s] = 1.0;
    }
    return Status::Ok();
  }
  pos_ = at;
  return Error("start: expected " + std::to_string(S) + " probabilities, 'uniform' or a state");
}

Status PomdpParser::ParseTransition() {
  const int S = states_.count;
  int a = 0, s = 0, next = 0;
  VANTAGE_RETURN_IF_ERROR(ParseSpec(actions_, &a));
  std::vector<double> values;
  if (IsColon(pos_)) {
    ++pos_;
    VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &s));
    if (IsColon(pos_)) {
      ++pos_;
      VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &next));
      VANTAGE_RETURN_IF_ERROR(ParseNumbers(1, &values));
      ForEach(a, actions_.count, [&](int ai) {
        ForEach(s, S, [&](int si) { ForEach(next, S, [&](int ni) { SetEntry(&t_[ai][si], ni, values[0]); }); });
      });
      return Status::Ok();
    }
    if (!AtEnd() && tokens_[pos_].text == "uniform") {
      ++pos_;
      values.assign(S, 1.0 / S);
    } else {
      VANTAGE_RETURN_IF_ERROR(ParseNumbers(S, &values));
    }
    ForEach(a, actions_.count, [&](int ai) {
      ForEach(s, S, [&](int si) {
        for (int ni = 0; ni < S; ++ni) SetEntry(&t_[ai][si], ni, values[ni]);
      });
    });
    return Status::Ok();
  }
  const std::size_t n = static_cast<std::size_t>(S) * S;
  if (!AtEnd() && tokens_[pos_].text == "identity") {
    ++pos_;
    values.assign(n, 0.0);
    for (int i = 0; i < S; ++i) values[static_cast<std::size_t>(i) * S + i] = 1.0;
  } else if (!AtEnd() && tokens_[pos_].text == "uniform") {
    ++pos_;
    values.assign(n, 1.0 / S);
  } else {
    VANTAGE_RETURN_IF_ERROR(ParseNumbers(n, &values));
  }
  ForEach(a, actions_.count, [&](int ai) {
    for (int si = 0; si < S; ++si)
      for (int ni = 0; ni < S; ++ni) SetEntry(&t_[ai][si], ni, values[static_cast<std::size_t>(si) * S + ni]);
  });
  return Status::Ok();
}

Status PomdpParser::ParseObservation() {
  const int S = states_.count, Z = observations_.count;
  int a = 0, next = 0, z = 0;
  VANTAGE_RETURN_IF_ERROR(ParseSpec(actions_, &a));
  std::vector<double> values;
  if (IsColon(pos_)) {
    ++pos_;
    VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &next));
    if (IsColon(pos_)) {
      ++pos_;
      VANTAGE_RETURN_IF_ERROR(ParseSpec(observations_, &z));
      VANTAGE_RETURN_IF_ERROR(ParseNumbers(1, &values));
      ForEach(a, actions_.count, [&](int ai) {
        ForEach(next, S, [&](int ni) { ForEach(z, Z, [&](int zi) { SetEntry(&o_[ai][ni], zi, values[0]); }); });
      });
      return Status::Ok();
    }
    if (!AtEnd() && tokens_[pos_].text == "uniform") {
      ++pos_;
      values.assign(Z, 1.0 / Z);
    } else {
      VANTAGE_RETURN_IF_ERROR(ParseNumbers(Z, &values));
    }
    ForEach(a, actions_.count, [&](int ai) {
      ForEach(next, S, [&](int ni) {
        for (int zi = 0; zi < Z; ++zi) SetEntry(&o_[ai][ni], zi, values[zi]);
      });
    });
    return Status::Ok();
  }
  const std::size_t n = static_cast<std::size_t>(S) * Z;
  if (!AtEnd() && tokens_[pos_].text == "uniform") {
    ++pos_;
    values.assign(n, 1.0 / Z);
  } else {
    VANTAGE_RETURN_IF_ERROR(ParseNumbers(n, &values));
  }
  ForEach(a, actions_.count, [&](int ai) {
    for (int ni = 0; ni < S; ++ni)
      for (int zi = 0; zi < Z; ++zi) SetEntry(&o_[ai][ni], zi, values[static_cast<std::size_t>(ni) * Z + zi]);
  });
  return Status::Ok();
}

Status PomdpParser::ParseReward() {
  const int S = states_.count, Z = observations_.count;
  RewardStatement r;
  VANTAGE_RETURN_IF_ERROR(ParseSpec(actions_, &r.a));
  VANTAGE_RETURN_IF_ERROR(ExpectColon());
  VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &r.s));
  std::vector<double> values;
  if (IsColon(pos_)) {
    ++pos_;
    VANTAGE_RETURN_IF_ERROR(ParseSpec(states_, &r.next));
    if (IsColon(pos_)) {
      ++pos_;
      VANTAGE_RETURN_IF_ERROR(ParseSpec(observations_, &r.z));
      VANTAGE_RETURN_IF_ERROR(ParseNumbers(1, &values));
      r.value = values[0];
      rewards_.push_back(r);
      return Status::Ok();
    }
    VANTAGE_RETURN_IF_ERROR(ParseNumbers(Z, &values));
    for (int zi = 0; zi < Z; ++zi) {
      r.z = zi;
      r.value = values[zi];
      rewards_.push_back(r);
    }
    return Status::Ok();
  }
  VANTAGE_RETURN_IF_ERROR(ParseNumbers(static_cast<std::size_t>(S) * Z, &values));
  for (int ni = 0; ni < S; ++ni)
    for (int zi = 0; zi < Z; ++zi) {
      r.next = ni;
      r.z = zi;
      r.value = values[static_cast<std::size_t>(ni) * Z + zi];
      rewards_.push_back(r);
    }
  return Status::Ok();
}

void PomdpParser::ComputeRewards(PomdpModel* model) const {
  const int S = states_.count, A = actions_.count;
  // Statements that fix R for every (s', z) set a base value; the others are
  // applied, in order, per (s', z) after the last base for that (a, s).
  std::vector<double> base(static_cast<std::size_t>(A) * S, 0.0);
  std::vector<int> base_seq(static_cast<std::size_t>(A) * S, -1);
  std::vector<std::vector<int>> specific(static_cast<std::size_t>(A) * S);
  for (int i = 0; i < static_cast<int>(rewards_.size()); ++i) {
    const RewardStatement& r = rewards_[i];
    const bool whole = r.next < 0 && r.z < 0;
    ForEach(r.a, A, [&](int a) {
      ForEach(r.s, S, [&](int s) {
        const std::size_t k = static_cast<std::size_t>(a) * S + s;
        if (whole) {
          base[k] = r.value;
          base_seq[k] = i;
          specific[k].clear();
        } else {
          specific[k].push_back(i);
        }
      });
    });
  }
  model->reward.assign(A, std::vector<double>(S, 0.0));
  for (int a = 0; a < A; ++a)
    for (int s = 0; s < S; ++s) {
      const std::size_t k = static_cast<std::size_t>(a) * S + s;
      if (specific[k].empty()) {
        model->reward[a][s] = base[k];
        continue;
      }
      double expected = 0.0;
      for (const SparseEntry& t : model->transition[a][s])
        for (const SparseEntry& o : model->observation[a][t.index]) {
          double value = base[k];
          for (int i : specific[k]) {
            const RewardStatement& r = rewards_[i];
            if ((r.next < 0 || r.next == t.index) && (r.z < 0 || r.z == o.index)) value = r.value;
          }
          expected += t.p * o.p * value;
        }
      model->reward[a][s] = expected;
    }
  if (cost_)
    for (auto& row : model->reward)
      for (double& v : row) v = -v;
}

Result<PomdpModel> PomdpParser::Parse() {
  while (!AtEnd()) {
    if (!StatementAt(pos_)) return Error("expected a statement, got '" + tokens_[pos_].text + "'");
    const std::string word = tokens_[pos_].text;
    ++pos_;
    bool include = false, exclude = false;
    if (word == "start" && !IsColon(pos_)) {
      include = tokens_[pos_].text == "include";
      exclude = !include;
      ++pos_;
    }
    VANTAGE_RETURN_IF_ERROR(ExpectColon());
    if (word == "discount") {
      std::vector<double> v;
      VANTAGE_RETURN_IF_ERROR(ParseNumbers(1, &v));
      discount_ = v[0];
    } else if (word == "values") {
      if (AtEnd() || (tokens_[pos_].text != "reward" && tokens_[pos_].text != "cost"))
        return Error("values: expected 'reward' or 'cost'");
      cost_ = tokens_[pos_].text == "cost";
      ++pos_;
    } else if (word == "states" || word == "actions" || word == "observations") {
      Domain* d = word == "states" ? &states_ : word == "actions" ? &actions_ : &observations_;
      VANTAGE_RETURN_IF_ERROR(ParseDomain(d));
      if (Preamble() && t_.empty()) {
        t_.assign(actions_.count, std::vector<std::vector<SparseEntry>>(states_.count));
        o_.assign(actions_.count, std::vector<std::vector<SparseEntry>>(states_.count));
      }
    } else {
      if (!Preamble()) return Error(word + ": states, actions and observations must be declared first");
      if (word == "start") {
        VANTAGE_RETURN_IF_ERROR(ParseStart(include, exclude));
      } else if (word == "T") {
        VANTAGE_RETURN_IF_ERROR(ParseTransition());
      } else if (word == "O") {
        VANTAGE_RETURN_IF_ERROR(ParseObservation());
      } else {
        VANTAGE_RETURN_IF_ERROR(ParseReward());
      }
    }
    if (!AtEnd() && !StatementAt(pos_)) return Error("unexpected '" + tokens_[pos_].text + "'");
  }
  if (discount_ < 0.0) return InvalidArgument("line " + std::to_string(Line()) + ": no discount line");
  if (!Preamble()) return InvalidArgument("line " + std::to_string(Line()) + ": states, actions or observations missing");

  PomdpModel model;
  model.num_states = states_.count;
  model.num_actions = actions_.count;
  model.num_observations = observations_.count;
  model.discount = discount_;
  model.state_names = states_.names;
  model.action_names = actions_.names;
  model.observation_names = observations_.names;
  model.initial_belief = start_.empty() ? std::vector<double>(states_.count, 1.0 / states_.count) : start_;
  auto drop_zeros = [](std::vector<std::vector<std::vector<SparseEntry>>> rows) {
    for (auto& per_action : rows)
      for (auto& row : per_action)
        row.erase(std::remove_if(row.begin(), row.end(), [](const SparseEntry& e) { return e.p == 0.0; }),
                  row.end());
    return rows;
  };
  model.transition = drop_zeros(t_);
  model.observation = drop_zeros(o_);
  ComputeRewards(&model);
  VANTAGE_RETURN_IF_ERROR(model.Validate());
  return model;
}

// ---------------------------------------------------------------------------
// .policy parsing: a tiny tag scanner, enough for APPL's flat layout.

struct Tag {
  std::string name;  // without '/'
  bool closing = false;
  std::map<std::string, std::string> attributes;
};

class PolicyParser {
 public:
  PolicyParser(const std::string& text, int num_states) : text_(text), num_states_(num_states) {}
  Result<PomdpPolicy> Parse();

 private:
  Status Error(const std::string& message) const {
    return DataLoss("policy line " + std::to_string(LineAt(pos_)) + ": " + message);
  }
  int LineAt(std::size_t pos) const {
    return 1 + static_cast<int>(std::count(text_.begin(), text_.begin() + std::min(pos, text_.size()), '\n'));
  }
  // The next tag from pos_, skipping <?...?> and <!--...-->; false at the end.
  Result<bool> NextTag(Tag* tag);
  // Text from pos_ up to "</name", which is consumed with its '>'.
  Result<std::string> Content(const std::string& name);
  Result<int> Action(const Tag& tag) const;

  const std::string& text_;
  const int num_states_;
  std::size_t pos_ = 0;
};

Result<bool> PolicyParser::NextTag(Tag* tag) {
  for (;;) {
    const std::size_t lt = text_.find('<', pos_);
    if (lt == std::string::npos) return false;
    pos_ = lt;
    if (text_.compare(lt, 2, "<?") == 0 || text_.compare(lt, 4, "<!--") == 0) {
      const bool comment = text_[lt + 1] == '!';
      const std::size_t close = text_.find(comment ? "-->" : "?>", lt + 2);
      if (close == std::string::npos) return Error(comment ? "unterminated comment" : "unterminated <?");
      pos_ = close + (comment ? 3 : 2);
      continue;
    }
    std::size_t i = lt + 1;
    auto skip_space = [&] {
      while (i < text_.size() && std::isspace(static_cast<unsigned char>(text_[i]))) ++i;
    };
    skip_space();
    tag->closing = i < text_.size() && text_[i] == '/';
    if (tag->closing) ++i;
    std::size_t j = i;
    while (j < text_.size() && (std::isalnum(static_cast<unsigned char>(text_[j])) || text_[j] == '_')) ++j;
    tag->name = text_.substr(i, j - i);
    if (tag->name.empty()) return Error("malformed tag");
    tag->attributes.clear();
    i = j;
    for (;;) {
      skip_space();
      if (i >= text_.size()) return Error("unterminated <" + tag->name + ">");
      if (text_[i] == '>' || (text_[i] == '/' && i + 1 < text_.size() && text_[i + 1] == '>')) {
        i += text_[i] == '>' ? 1 : 2;
        break;
      }
      j = i;
      while (j < text_.size() && (std::isalnum(static_cast<unsigned char>(text_[j])) || text_[j] == '_')) ++j;
      const std::string key = text_.substr(i, j - i);
      i = j;
      skip_space();
      if (key.empty() || i >= text_.size() || text_[i] != '=')
        return Error("malformed attribute in <" + tag->name + ">");
      ++i;
      skip_space();
      if (i >= text_.size() || (text_[i] != '"' && text_[i] != '\''))
        return Error("attribute " + key + " in <" + tag->name + "> needs a quoted value");
      const char quote = text_[i];
      const std::size_t close = text_.find(quote, i + 1);
      if (close == std::string::npos) return Error("unterminated value of attribute " + key);
      tag->attributes[key] = text_.substr(i + 1, close - i - 1);
      i = close + 1;
    }
    pos_ = i;
    return true;
  }
}

Result<std::string> PolicyParser::Content(const std::string& name) {
  const std::string close = "</" + name;
  const std::size_t at = text_.find(close, pos_);
  if (at == std::string::npos) return Error("<" + name + "> is not closed");
  const std::size_t gt = text_.find('>', at);
  if (gt == std::string::npos) return Error("</" + name + " is not terminated");
  std::string content = text_.substr(pos_, at - pos_);
  pos_ = gt + 1;
  return content;
}

Result<int> PolicyParser::Action(const Tag& tag) const {
  const auto it = tag.attributes.find("action");
  int action = 0;
  if (it == tag.attributes.end()) return Error("<" + tag.name + "> has no action attribute");
  if (!ParseIndex(it->second, &action)) return Error("<" + tag.name + "> has a bad action '" + it->second + "'");
  return action;
}

Result<PomdpPolicy> PolicyParser::Parse() {
  PomdpPolicy policy;
  policy.num_states = num_states_;
  bool in_alpha_vector = false, seen_alpha_vector = false;
  int declared_vectors = -1;
  Tag tag;
  for (;;) {
    VANTAGE_ASSIGN_OR_RETURN(const bool more, NextTag(&tag));
    if (!more) break;
    if (tag.name == "AlphaVector") {
      if (tag.closing) {
        in_alpha_vector = false;
        continue;
      }
      in_alpha_vector = seen_alpha_vector = true;
      int length = 0;
      const auto len = tag.attributes.find("vectorLength");
      if (len == tag.attributes.end() || !ParseIndex(len->second, &length))
        return Error("<AlphaVector> needs a vectorLength");
      if (length != num_states_)  // a well-formed policy of another model
        return InvalidArgument("policy line " + std::to_string(LineAt(pos_)) + ": vectorLength " +
                               std::to_string(length) + " does not match the model's " + std::to_string(num_states_) +
                               " states");
      const auto obs = tag.attributes.find("numObsValue");
      if (obs != tag.attributes.end() && obs->second != "1")
        return Error("numObsValue " + obs->second + " is not supported (only plain POMDP policies, 1)");
      const auto count = tag.attributes.find("numVectors");
      if (count != tag.attributes.end() && !ParseIndex(count->second, &declared_vectors))
        return Error("bad numVectors '" + count->second + "'");
    } else if ((tag.name == "Vector" || tag.name == "SparseVector") && !tag.closing) {
      if (!in_alpha_vector) return Error("<" + tag.name + "> outside <AlphaVector>");
      VANTAGE_ASSIGN_OR_RETURN(const int action, Action(tag));
      AlphaVector alpha{action, std::vector<double>(num_states_, 0.0)};
      if (tag.name == "Vector") {
        const int line = LineAt(pos_);
        VANTAGE_ASSIGN_OR_RETURN(const std::string content, Content("Vector"));
        std::istringstream in(content);
        std::string word;
        int n = 0;
        while (in >> word) {
          double v = 0.0;
          if (!ParseNumber(word, &v))
            return DataLoss("policy line " + std::to_string(line) + ": bad value '" + word + "'");
          if (n < num_states_) alpha.values[n] = v;
          ++n;
        }
        if (n != num_states_)
          return DataLoss("policy line " + std::to_string(line) + ": <Vector> has " + std::to_string(n) +
                          " values, vectorLength is " + std::to_string(num_states_));
      } else {
        for (;;) {
          VANTAGE_ASSIGN_OR_RETURN(const bool found, NextTag(&tag));
          if (!found) return Error("<SparseVector> is not closed");
          if (tag.name == "SparseVector" && tag.closing) break;
          if (tag.name != "Entry" || tag.closing) return Error("unexpected <" + tag.name + "> in <SparseVector>");
          VANTAGE_ASSIGN_OR_RETURN(const std::string content, Content("Entry"));
          std::istringstream in(content);
          std::string index_word, value_word, extra;
          int index = 0;
          double v = 0.0;
          if (!(in >> index_word >> value_word) || (in >> extra) || !ParseIndex(index_word, &index) ||
              !ParseNumber(value_word, &v))
            return Error("<Entry> must hold 'index value'");
          if (index >= num_states_)
            return Error("<Entry> index " + std::to_string(index) + " outside [0, " + std::to_string(num_states_) + ")");
          alpha.values[index] = v;
        }
      }
      policy.alpha_vectors.push_back(std::move(alpha));
    }
  }
  if (!seen_alpha_vector) return DataLoss("policy has no <AlphaVector> element");
  if (declared_vectors >= 0 && declared_vectors != static_cast<int>(policy.alpha_vectors.size()))
    return DataLoss("numVectors is " + std::to_string(declared_vectors) + " but the policy has " +
                    std::to_string(policy.alpha_vectors.size()) + " vectors");
  return policy;
}

}  // namespace

// ---------------------------------------------------------------------------

Result<std::string> FormatPomdp(const PomdpModel& model) {
  VANTAGE_RETURN_IF_ERROR(model.Validate());
  VANTAGE_RETURN_IF_ERROR(CheckNamesForFormat(model.state_names, "states"));
  VANTAGE_RETURN_IF_ERROR(CheckNamesForFormat(model.action_names, "actions"));
  VANTAGE_RETURN_IF_ERROR(CheckNamesForFormat(model.observation_names, "observations"));
  const auto& sn = model.state_names;
  const auto& an = model.action_names;
  const auto& zn = model.observation_names;
  std::string out;
  out += "# POMDP written by Vantage (core/active/pomdp_io)\n";
  out += "discount: " + FormatNumber(model.discount) + "\n";
  out += "values: reward\n";
  out += "states: " + NameList(sn, model.num_states) + "\n";
  out += "actions: " + NameList(an, model.num_actions) + "\n";
  out += "observations: " + NameList(zn, model.num_observations) + "\n";
  out += "start:";
  for (double p : model.initial_belief) out += " " + FormatNumber(p);
  out += "\n\n";
  for (int a = 0; a < model.num_actions; ++a)
    for (int s = 0; s < model.num_states; ++s)
      for (const SparseEntry& e : model.transition[a][s])
        if (e.p != 0.0)
          out += "T: " + Ref(an, a) + " : " + Ref(sn, s) + " : " + Ref(sn, e.index) + " " + FormatNumber(e.p) + "\n";
  out += "\n";
  for (int a = 0; a < model.num_actions; ++a)
    for (int s = 0; s < model.num_states; ++s)
      for (const SparseEntry& e : model.observation[a][s])
        if (e.p != 0.0)
          out += "O: " + Ref(an, a) + " : " + Ref(sn, s) + " : " + Ref(zn, e.index) + " " + FormatNumber(e.p) + "\n";
  out += "\n";
  for (int a = 0; a < model.num_actions; ++a)
    for (int s = 0; s < model.num_states; ++s)
      if (model.reward[a][s] != 0.0)
        out += "R: " + Ref(an, a) + " : " + Ref(sn, s) + " : * : * " + FormatNumber(model.reward[a][s]) + "\n";
  return out;
}

Status WritePomdpFile(const PomdpModel& model, const std::string& path) {
  VANTAGE_ASSIGN_OR_RETURN(const std::string text, FormatPomdp(model));
  return WriteText(text, path);
}

Result<PomdpModel> ParsePomdpString(const std::string& text) { return PomdpParser(text).Parse(); }

Result<PomdpModel> ParsePomdpFile(const std::string& path) {
  VANTAGE_ASSIGN_OR_RETURN(const std::string text, ReadText(path));
  Result<PomdpModel> model = ParsePomdpString(text);
  if (!model.ok()) return DataLoss(path + ": " + model.status().message());
  return model;
}

Result<std::string> FormatPolicy(const PomdpPolicy& policy, const std::string& model_name) {
  if (policy.num_states < 1)
    return InvalidArgument("policy num_states must be >= 1 (got " + std::to_string(policy.num_states) + ")");
  if (model_name.find_first_of("<>&\"'") != std::string::npos)
    return InvalidArgument("model_name '" + model_name + "' has characters that need XML escaping");
  std::string out;
  out += "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n";
  out += "<Policy version=\"0.1\" type=\"value\" model=\"" + model_name + "\" >\n";
  out += "<AlphaVector vectorLength=\"" + std::to_string(policy.num_states) + "\" numObsValue=\"1\" numVectors=\"" +
         std::to_string(policy.alpha_vectors.size()) + "\">\n";
  for (std::size_t k = 0; k < policy.alpha_vectors.size(); ++k) {
    const AlphaVector& alpha = policy.alpha_vectors[k];
    if (static_cast<int>(alpha.values.size()) != policy.num_states)
      return InvalidArgument("alpha vector " + std::to_string(k) + " has " + std::to_string(alpha.values.size()) +
                             " values, expected " + std::to_string(policy.num_states));
    if (alpha.action < 0)
      return InvalidArgument("alpha vector " + std::to_string(k) + " has action " + std::to_string(alpha.action));
    out += "<Vector action=\"" + std::to_string(alpha.action) + "\" obsValue=\"0\">";
    for (double v : alpha.values) {
      if (!std::isfinite(v)) return InvalidArgument("alpha vector " + std::to_string(k) + " has a non-finite value");
      out += FormatNumber(v) + " ";
    }
    out += "</Vector>\n";
  }
  out += "</AlphaVector> </Policy>\n";
  return out;
}

Status WritePolicyFile(const PomdpPolicy& policy, const std::string& path, const std::string& model_name) {
  VANTAGE_ASSIGN_OR_RETURN(const std::string text, FormatPolicy(policy, model_name));
  return WriteText(text, path);
}

Result<PomdpPolicy> ParsePolicy(const std::string& text, int num_states) {
  if (num_states < 1) return InvalidArgument("num_states must be >= 1 (got " + std::to_string(num_states) + ")");
  return PolicyParser(text, num_states).Parse();
}

Result<PomdpPolicy> ReadPolicyFile(const std::string& path, int num_states) {
  if (num_states < 1) return InvalidArgument("num_states must be >= 1 (got " + std::to_string(num_states) + ")");
  VANTAGE_ASSIGN_OR_RETURN(const std::string text, ReadText(path));
  return PolicyParser(text, num_states).Parse();
}

}  // namespace vantage
