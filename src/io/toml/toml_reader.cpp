#include "toml/toml_reader.hpp"
#include "toml/toml_text.hpp"

#include "r2r/io/suggest.hpp"

#include <cmath>
#include <cstdlib>

#include "r2r/error.hpp"

namespace r2r::io {

namespace {
std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}
}  // namespace

TableReader::TableReader(const toml::table& table, std::string file, std::string prefix)
    : t_(&table), file_(std::move(file)), prefix_(std::move(prefix)) {}

bool TableReader::has(std::string_view key) const { return t_->contains(key); }

std::string TableReader::field(std::string_view key) const {
  return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
}

void TableReader::fail_node(const toml::node* n, std::string_view key, std::string_view rule) const {
  std::string where = file_;
  const toml::source_region* src = n ? &n->source() : &t_->source();
  if (src->begin.line > 0) where += ":" + std::to_string(src->begin.line);
  throw ConfigError(where + ": " + check::printable(field(key), 120) + ": " + std::string(rule));
}

std::string TableReader::location(std::string_view key) const {
  const toml::node* n = t_->get(key);
  const toml::source_region& src = n ? n->source() : t_->source();
  return src.begin.line > 0 ? file_ + ":" + std::to_string(src.begin.line) : file_;
}

void TableReader::fail(std::string_view key, std::string_view rule) const {
  fail_node(t_->get(key), key, rule);
}

namespace {
void apply_rule(const TableReader& r, const toml::node* n, std::string_view key, double v, Rule rule,
                const std::string& what) {
  if (!std::isfinite(v)) r.fail_node(n, key, what + "must be finite (got " + check::fmt(v) + ")");
  if (!keeps_rule(v, rule))
    r.fail_node(n, key, what + (rule == Rule::kPositive ? "must be > 0" : "must be >= 0") + " (got " + check::fmt(v) + ")");
}

std::optional<double> as_number(const toml::node& n) {
  if (auto i = n.as_integer()) return static_cast<double>(i->get());
  if (auto f = n.as_floating_point()) return f->get();
  return std::nullopt;
}
}  // namespace

double TableReader::number(std::string_view key, double def, Rule rule) {
  if (!has(key)) {
    read_.insert(std::string(key));  // known, absent: a candidate for "did you mean"
    return def;
  }
  return number(key, rule);
}

double TableReader::number(std::string_view key, Rule rule) {
  read_.insert(std::string(key));
  const toml::node* n = t_->get(key);
  if (!n) fail(key, "is required");
  const auto v = as_number(*n);
  if (!v) fail_node(n, key, "must be a number (got " + type_name(*n) + ")");
  apply_rule(*this, n, key, *v, rule, "");
  return *v;
}

std::int64_t TableReader::integer(std::string_view key, std::int64_t def, std::int64_t min_value,
                                  std::int64_t max_value) {
  read_.insert(std::string(key));
  const toml::node* n = t_->get(key);
  if (!n) return def;
  const auto* i = n->as_integer();
  if (!i) fail_node(n, key, "must be an integer (got " + type_name(*n) + ")");
  if (i->get() < min_value)
    fail_node(n, key, "must be >= " + std::to_string(min_value) + " (got " + std::to_string(i->get()) + ")");
  if (i->get() > max_value)
    fail_node(n, key, "must be <= " + std::to_string(max_value) + " (got " + std::to_string(i->get()) + ")");
  return i->get();
}

bool TableReader::boolean(std::string_view key, bool def) {
  read_.insert(std::string(key));
  const toml::node* n = t_->get(key);
  if (!n) return def;
  const auto* b = n->as_boolean();
  if (!b) fail_node(n, key, "must be true or false (got " + type_name(*n) + ")");
  return b->get();
}

std::string TableReader::string(std::string_view key, std::string def, const std::vector<std::string>& allowed) {
  read_.insert(std::string(key));
  const toml::node* n = t_->get(key);
  if (!n) return def;
  const auto* s = n->as_string();
  if (!s) fail_node(n, key, "must be a string (got " + type_name(*n) + ")");
  std::string v = s->get();
  if (!allowed.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& a : allowed) {
      ok = ok || a == v;
      list += (list.empty() ? "" : ", ") + ("\"" + a + "\"");
    }
    if (!ok) fail_node(n, key, "must be one of " + list + " (got " + check::quote(v, 60) + ")");
  }
  return v;
}

std::vector<double> TableReader::numbers(std::string_view key, int n, double def, Rule rule) {
  read_.insert(std::string(key));
  const toml::node* node = t_->get(key);
  if (!node) return std::vector<double>(static_cast<std::size_t>(n), def);
  if (auto v = as_number(*node)) {
    apply_rule(*this, node, key, *v, rule, "");
    return std::vector<double>(static_cast<std::size_t>(n), *v);
  }
  const auto* arr = node->as_array();
  if (!arr) fail_node(node, key, "must be a number or an array of numbers (got " + type_name(*node) + ")");
  if (static_cast<int>(arr->size()) != n)
    fail_node(node, key, "must have " + std::to_string(n) + " entries, one per span/roller (got " +
                             std::to_string(arr->size()) + ")");
  return array_values(*arr, key, rule);
}

std::optional<std::vector<double>> TableReader::number_array(std::string_view key, Rule rule) {
  read_.insert(std::string(key));
  const toml::node* node = t_->get(key);
  if (!node) return std::nullopt;
  const auto* arr = node->as_array();
  if (!arr) fail_node(node, key, "must be an array of numbers (got " + type_name(*node) + ")");
  return array_values(*arr, key, rule);
}

std::vector<double> TableReader::array_values(const toml::array& arr, std::string_view key, Rule rule) const {
  std::vector<double> out;
  for (std::size_t k = 0; k < arr.size(); ++k) {
    const auto v = as_number(*arr.get(k));
    const std::string what = "entry " + std::to_string(k + 1) + " ";
    if (!v) fail_node(arr.get(k), key, what + "must be a number (got " + type_name(*arr.get(k)) + ")");
    apply_rule(*this, arr.get(k), key, *v, rule, what);
    out.push_back(*v);
  }
  return out;
}

std::optional<TableReader> TableReader::table(std::string_view key) {
  read_.insert(std::string(key));
  const toml::node* n = t_->get(key);
  if (!n) return std::nullopt;
  const auto* t = n->as_table();
  if (!t) fail_node(n, key, "must be a table (got " + type_name(*n) + ")");
  return TableReader(*t, file_, field(key));
}

const toml::node* TableReader::node(std::string_view key) {
  read_.insert(std::string(key));
  return t_->get(key);
}

// ":line" of the key a core validation message starts with ("reference.tension[3] = ...",
// "line.J[2] = ...", "plant.line: ..."): the array entry (1-based in messages) if the file has
// one there, else the key, else the nearest enclosing table the file has; "" if none.
std::string source_line(const toml::table& doc, const std::string& msg) {
  const std::size_t end = msg.find_first_of(" :=");
  std::string key = msg.substr(0, end);
  std::vector<std::string> paths;
  if (const auto lb = key.find('['); lb != std::string::npos) {
    const auto rb = key.find(']', lb);
    long idx = 0;
    if (rb != std::string::npos) idx = std::strtol(key.substr(lb + 1, rb - lb - 1).c_str(), nullptr, 10);
    key.resize(lb);
    if (idx >= 1) paths.push_back(key + "[" + std::to_string(idx - 1) + "]");
  }
  for (std::string k = key; !k.empty();) {
    paths.push_back(k);
    const auto dot = k.rfind('.');
    if (dot == std::string::npos) break;
    k.resize(dot);
  }
  for (const auto& p : paths) {
    const toml::node_view<const toml::node> v = doc.at_path(p);
    if (v && v.node()->source().begin.line > 0) return ":" + std::to_string(v.node()->source().begin.line);
  }
  return "";
}

void throw_located(const toml::table& doc, const std::string& file, const std::string& msg) {
  std::string m = msg;
  if (m.rfind(file + ":", 0) == 0) {
    const std::string rest = m.substr(file.size() + 1);
    if (!rest.empty() && rest[0] >= '0' && rest[0] <= '9') throw ConfigError(m);  // already has a line
    m = rest.rfind(' ', 0) == 0 ? rest.substr(1) : rest;                         // "file: key ..." -> locate
  }
  throw ConfigError(file + source_line(doc, m) + ": " + m);
}

std::optional<std::string> toml_literal(const toml::node& v) {
  if (const auto* x = v.as_floating_point()) return toml_text::number(x->get(), true);  // a float stays a float
  if (const auto* x = v.as_integer()) return std::to_string(x->get());
  if (const auto* x = v.as_boolean()) return std::string(x->get() ? "true" : "false");
  if (const auto* x = v.as_string()) return toml_text::quoted(x->get());
  std::string s;
  if (const auto* a = v.as_array()) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const std::optional<std::string> e = toml_literal(*a->get(i));
      if (!e) return std::nullopt;
      s += (i ? ", " : "") + *e;
    }
    return "[" + s + "]";
  }
  if (const auto* t = v.as_table()) {
    for (const auto& [k, x] : *t) {
      const std::optional<std::string> e = toml_literal(x);
      if (!e) return std::nullopt;
      s += (s.empty() ? "" : ", ") + toml_text::quoted(std::string(k.str())) + " = " + *e;
    }
    return "{ " + s + " }";
  }
  return std::nullopt;
}

void TableReader::finish() const {
  for (const auto& [k, v] : *t_) {
    if (!read_.contains(k.str()))
      fail_node(&v, k.str(), "unknown key" + did_you_mean(k.str(), std::vector<std::string>(read_.begin(), read_.end())));
  }
}

}  // namespace r2r::io
