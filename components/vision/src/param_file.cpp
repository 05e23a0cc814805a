// pbd::vision — in-place parameter edits of a composition file (see param_file.hpp).
#include <pbd/vision/param_file.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace pbd::vision {

namespace {

/// `${...}` replaced by as many 'x' (same positions), so that yaml-cpp can parse the raw text.
std::string mask_references(std::string s) {
  for (std::size_t i = s.find("${"); i != std::string::npos; i = s.find("${", i)) {
    const std::size_t e = s.find('}', i);
    if (e == std::string::npos) break;
    std::fill(s.begin() + static_cast<long>(i), s.begin() + static_cast<long>(e) + 1, 'x');
    i = e + 1;
  }
  return s;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  std::string line;
  std::istringstream in(s);
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

struct Edit {
  int line;
  std::size_t begin, end;   // columns [begin, end) replaced
  std::string text;
  bool insert_line = false;   // insert `text` as a new line before `line`
};

/// The end column of a flow scalar/sequence value starting at `col` on `s`.
std::size_t flow_value_end(const std::string& s, std::size_t col, bool in_flow_map, const std::string& where) {
  if (col < s.size() && s[col] == '[') {
    int depth = 0;
    for (std::size_t i = col; i < s.size(); ++i) {
      if (s[i] == '[') ++depth;
      if (s[i] == ']' && --depth == 0) return i + 1;
    }
    throw ParamFileError(where + ": the value spans several lines; write it on one line or edit it by hand");
  }
  std::size_t i = col;
  while (i < s.size() && !(in_flow_map && (s[i] == ',' || s[i] == '}')) && !(s[i] == '#' && i > 0 && s[i - 1] == ' ')) ++i;
  while (i > col && s[i - 1] == ' ') --i;
  return i;
}

YAML::Node find_component(const YAML::Node& root, const std::string& component, const std::string& label) {
  YAML::Node by_type;
  int types = 0;
  if (root["processes"] && root["processes"].IsSequence()) {
    for (const YAML::Node& p : root["processes"]) {
      if (!p.IsMap() || !p["components"] || !p["components"].IsSequence()) continue;
      for (const YAML::Node& c : p["components"]) {
        if (!c.IsMap()) continue;
        if (c["name"] && c["name"].IsScalar() && c["name"].Scalar() == component) return c;
        if (c["type"] && c["type"].IsScalar() && c["type"].Scalar() == component && !c["name"]) {
          by_type = c;
          ++types;
        }
      }
    }
  }
  if (types == 1) return by_type;
  throw ParamFileError(label + ": no component named `" + component + "`" +
                       (types > 1 ? " (and several unnamed ones of that type)" : "") + " under processes[*].components");
}

}  // namespace

static std::string set_params(const std::string& yaml, const std::string& component,
                              const std::vector<std::pair<std::string, std::string>>& values, const std::string& label);

std::string set_component_params(const std::string& yaml, const std::string& component,
                                 const std::vector<std::pair<std::string, std::string>>& values, const std::string& label) {
  try {
    return set_params(yaml, component, values, label);
  } catch (const YAML::Exception& e) {
    throw ParamFileError(label + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg + " (component `" + component + "`)");
  }
}

static std::string set_params(const std::string& yaml, const std::string& component,
                              const std::vector<std::pair<std::string, std::string>>& values, const std::string& label) {
  const std::string masked = mask_references(yaml);
  YAML::Node root;
  try {
    root = YAML::Load(masked);
  } catch (const YAML::Exception& e) {
    throw ParamFileError(label + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  const YAML::Node comp = find_component(root, component, label);
  std::vector<std::string> lines = split_lines(yaml);
  std::vector<Edit> edits;
  const YAML::Node params = comp["params"];
  if (!params) {
    const YAML::Mark m = comp.Mark();
    std::string text(static_cast<std::size_t>(m.column), ' ');
    text += "params: {";
    for (std::size_t k = 0; k < values.size(); ++k) text += (k ? ", " : " ") + values[k].first + ": " + values[k].second;
    text += " }";
    edits.push_back({m.line + 1, 0, 0, text, true});
  } else {
    if (!params.IsMap()) throw ParamFileError(label + ":" + std::to_string(params.Mark().line + 1) + ": params of `" + component + "` is not a map");
    const YAML::Mark pm = params.Mark();
    const bool flow = pm.line < static_cast<int>(lines.size()) && static_cast<std::size_t>(pm.column) < lines[static_cast<std::size_t>(pm.line)].size() &&
                      lines[static_cast<std::size_t>(pm.line)][static_cast<std::size_t>(pm.column)] == '{';
    std::vector<std::string> added;
    for (const auto& [key, value] : values) {
      const YAML::Node v = params[key];
      const std::string where = label + ":" + std::to_string((v ? v.Mark().line : pm.line) + 1) + ": " + component + "." + key;
      if (v) {
        const YAML::Mark vm = v.Mark();
        const std::string& s = lines[static_cast<std::size_t>(vm.line)];
        if (v.IsSequence() && (static_cast<std::size_t>(vm.column) >= s.size() || s[static_cast<std::size_t>(vm.column)] != '['))
          throw ParamFileError(where + ": a block sequence; write it as [a, b, ...] on one line or edit it by hand");
        const std::size_t end = flow_value_end(s, static_cast<std::size_t>(vm.column), flow, where);
        edits.push_back({vm.line, static_cast<std::size_t>(vm.column), end, value});
      } else {
        added.push_back(key + ": " + value);
      }
    }
    if (!added.empty()) {
      if (flow) {
        std::string text = " ";
        for (const std::string& a : added) text += a + ",";
        edits.push_back({pm.line, static_cast<std::size_t>(pm.column) + 1, static_cast<std::size_t>(pm.column) + 1, text});
      } else {
        for (auto it = added.rbegin(); it != added.rend(); ++it)
          edits.push_back({pm.line, 0, 0, std::string(static_cast<std::size_t>(pm.column), ' ') + *it, true});
      }
    }
  }
  std::stable_sort(edits.begin(), edits.end(), [](const Edit& a, const Edit& b) {
    return a.line != b.line ? a.line > b.line : a.begin > b.begin;
  });
  for (const Edit& e : edits) {
    if (e.insert_line) {
      lines.insert(lines.begin() + std::min<long>(e.line, static_cast<long>(lines.size())), e.text);
    } else {
      std::string& s = lines[static_cast<std::size_t>(e.line)];
      s = s.substr(0, e.begin) + e.text + s.substr(e.end);
    }
  }
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  // read back
  YAML::Node check;
  try {
    check = YAML::Load(mask_references(out));
  } catch (const YAML::Exception& e) {
    throw ParamFileError(label + ": the edited text does not parse (" + e.msg + "); the file was not changed");
  }
  const YAML::Node cp = find_component(check, component, label)["params"];
  for (const auto& [key, value] : values) {
    if (!cp || !cp[key] || YAML::Dump(cp[key]) != YAML::Dump(YAML::Load(value)))
      throw ParamFileError(label + ": " + component + "." + key + " did not read back as " + value + "; the file was not changed");
  }
  return out;
}

void update_param_file(const std::string& path, const std::string& component,
                       const std::vector<std::pair<std::string, std::string>>& values) {
  std::ifstream in(path);
  if (!in) throw ParamFileError(path + ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string out = set_component_params(ss.str(), component, values, path);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << out;
    if (!f) throw ParamFileError(tmp + ": cannot write");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw ParamFileError(path + ": cannot replace");
}

}  // namespace pbd::vision
