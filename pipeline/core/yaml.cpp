#include "pipeline/core/yaml.h"

#include <yaml-cpp/anchor.h>
#include <yaml-cpp/eventhandler.h>

#include <sstream>
#include <unordered_map>
#include <vector>

#include "pipeline/core/atomic_file.h"

namespace sylva {

namespace {

SourceLoc mark_loc(const std::string& file, const YAML::Mark& m) {
  if (m.line < 0) return SourceLoc{file, 0, 0};
  return SourceLoc{file, m.line + 1, m.column + 1};
}

struct TooDeep {
  YAML::Mark mark;
};

// The checking pass over the parser's events (see yaml.h). Keeps one frame per open
// collection; a mapping's frame alternates between expecting a key and its value.
class StructureCheck final : public YAML::EventHandler {
 public:
  StructureCheck(const std::string& file, const std::string& text) : file_(file), text_(text) {}
  std::vector<Diagnostic> problems;

  void OnDocumentStart(const YAML::Mark& m) override {
    stack_.clear();
    if (++documents_ == 1) first_ = m;
    if (documents_ != 2) return;
    if (m.pos == first_.pos)  // yaml-cpp made no progress: text it cannot read (a lone ',')
      problems.push_back({mark_loc(file_, m), "YAML syntax error: unexpected character '" +
                                                  std::string(1, text_char(m.pos)) + "'"});
    else
      problems.push_back({mark_loc(file_, m),
                          "a second YAML document starts here; a file holds one document "
                          "(remove the '---' line or split the file)"});
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t a) override { leaf(m, nullptr, a); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t a) override {
    for (const Frame& f : stack_)
      if (f.anchor == a) {
        problems.push_back({mark_loc(file_, m), "alias '*" + anchor_name(a) +
                                                    "' names a collection that contains it (a cycle)"});
        break;
      }
    leaf(m, nullptr, 0);
  }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                const std::string& value) override {
    leaf(m, &value, a);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                       YAML::EmitterStyle::value) override {
    open(m, /*map=*/false, a);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                  YAML::EmitterStyle::value) override {
    open(m, /*map=*/true, a);
  }
  void OnMapEnd() override { close(); }
  void OnAnchor(const YAML::Mark&, const std::string& name) override { pending_anchor_ = name; }

 private:
  struct Frame {
    bool map = false;
    YAML::anchor_t anchor = 0;
    bool key_next = true;  // map: the next node is a key
    std::string key;       // map: the current key ("" when it is not a scalar)
    size_t index = 0;      // list: index of the current item
    std::unordered_map<std::string, YAML::Mark> seen;  // map: scalar keys so far
  };

  // A node begins in the slot of the innermost collection.
  void begin(const YAML::Mark& m, const std::string* scalar, YAML::anchor_t a) {
    if (a != 0) anchors_[a] = pending_anchor_;
    pending_anchor_.clear();
    if (stack_.empty()) return;
    Frame& f = stack_.back();
    if (!f.map || !f.key_next) return;
    f.key = scalar ? *scalar : std::string();
    if (!scalar) return;  // null, alias or collection keys are not compared
    auto [it, fresh] = f.seen.emplace(*scalar, m);
    if (fresh) return;
    const std::string where = path();
    problems.push_back({mark_loc(file_, m),
                        "duplicate key '" + *scalar + "'" + (where.empty() ? "" : " in '" + where + "'") +
                            " (first at " + mark_loc(file_, it->second).str() +
                            "); a key may appear once in a mapping"});
  }
  // ... and ends: a mapping turns from its key to its value and back.
  void end() {
    if (stack_.empty()) return;
    Frame& f = stack_.back();
    if (f.map) f.key_next = !f.key_next;
    else ++f.index;
  }
  void leaf(const YAML::Mark& m, const std::string* scalar, YAML::anchor_t a) {
    begin(m, scalar, a);
    end();
  }
  void open(const YAML::Mark& m, bool map, YAML::anchor_t a) {
    begin(m, nullptr, a);
    if (static_cast<int>(stack_.size()) >= kMaxYamlDepth) throw TooDeep{m};
    Frame f;
    f.map = map;
    f.anchor = a;
    stack_.push_back(std::move(f));
  }
  void close() {
    if (!stack_.empty()) stack_.pop_back();
    end();
  }
  // Key path of the innermost collection ("terrain.ground_cover", "species[1]").
  std::string path() const {
    std::string p;
    for (size_t i = 0; i + 1 < stack_.size(); ++i) {
      const Frame& f = stack_[i];
      if (f.map) {
        if (!p.empty()) p += '.';
        p += f.key;
      } else {
        p += "[" + std::to_string(f.index) + "]";
      }
    }
    return p;
  }
  std::string anchor_name(YAML::anchor_t a) const {
    auto it = anchors_.find(a);
    return it == anchors_.end() ? std::string() : it->second;
  }

  char text_char(int pos) const {
    return pos >= 0 && static_cast<size_t>(pos) < text_.size() ? text_[static_cast<size_t>(pos)] : '?';
  }
  const std::string& file_;
  const std::string& text_;
  YAML::Mark first_;
  std::vector<Frame> stack_;
  int documents_ = 0;
  std::string pending_anchor_;
  std::unordered_map<YAML::anchor_t, std::string> anchors_;
};

InputError syntax_error(const std::string& name, const YAML::ParserException& e) {
  return InputError(mark_loc(name, e.mark), "YAML syntax error: " + e.msg);
}

// The checking pass; throws InputError with every problem found.
void check_structure(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  StructureCheck check(name, text);
  try {
    YAML::Parser parser(in);
    // At most two documents: the second is an error the check records, and yaml-cpp 0.7
    // returns an endless stream of empty documents for some malformed text (a lone ',').
    for (int docs = 0; docs < 2 && parser.HandleNextDocument(check); ++docs) {
    }
  } catch (const TooDeep& d) {
    throw InputError(mark_loc(name, d.mark),
                     "YAML nesting deeper than " + std::to_string(kMaxYamlDepth) +
                         " levels (kMaxYamlDepth): mappings and lists nest at most " +
                         std::to_string(kMaxYamlDepth) + " deep");
  } catch (const YAML::ParserException& e) {
    // Problems found before the syntax error come first, as they appear in the file.
    check.problems.push_back(syntax_error(name, e).diagnostics().front());
  }
  if (!check.problems.empty()) throw InputError(std::move(check.problems));
}

std::string too_large_message() {
  return "larger than " + std::to_string(kMaxYamlFileBytes >> 20) +
         " MiB, the limit on YAML files (kMaxYamlFileBytes)";
}

YamlFile parse(const std::string& text, const std::string& name,
               const std::filesystem::path& path) {
  if (text.size() > kMaxYamlFileBytes) throw InputError(SourceLoc{name}, too_large_message());
  check_structure(text, name);
  YamlFile f;
  f.name = name;
  f.path = path;
  try {
    f.root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw syntax_error(name, e);
  }
  return f;
}

}  // namespace

YamlFile load_yaml_file(const std::filesystem::path& path) {
  return parse(read_file(path, kMaxYamlFileBytes, too_large_message()), path.string(), path);
}

YamlFile parse_yaml_text(const std::string& text, const std::string& name) {
  return parse(text, name, {});
}

SourceLoc yaml_loc(const std::string& file, const YAML::Node& node) {
  SourceLoc loc{file, 0, 0};
  if (node.IsDefined()) {
    auto m = node.Mark();
    if (m.line >= 0) {
      loc.line = m.line + 1;
      loc.column = m.column + 1;
    }
  }
  return loc;
}

SourceLoc yaml_scalar_loc(const std::string& file, const YAML::Node& node, size_t offset) {
  SourceLoc loc = yaml_loc(file, node);
  if (!loc.known()) return loc;
  // yaml-cpp tags quoted (non-plain) scalars "!"; their text starts one column later.
  int quote = (node.Tag() == "!") ? 1 : 0;
  loc.column += quote + static_cast<int>(offset);
  return loc;
}

const char* yaml_type_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null: return "nothing";
    case YAML::NodeType::Scalar: return "a scalar";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a mapping";
    default: return "nothing";
  }
}

}  // namespace sylva
