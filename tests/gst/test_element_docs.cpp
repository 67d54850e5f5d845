// docs/element.md must describe exactly the properties the element has, with
// the type, default and mutability gst-inspect-1.0 shows.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "test_element_util.h"

#ifndef NAE_ELEMENT_DOC
#error "NAE_ELEMENT_DOC must name docs/element.md"
#endif

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(' ');
  const auto e = s.find_last_not_of(' ');
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

std::string format_double(double v) {
  if (v >= G_MAXDOUBLE) return "G_MAXDOUBLE";
  if (v <= -G_MAXDOUBLE) return "-G_MAXDOUBLE";
  char buf[64];
  g_snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string format_unsigned(guint64 v) {
  if (v == G_MAXUINT64) return "G_MAXUINT64";
  if (v == G_MAXUINT) return "G_MAXUINT";
  if (v == static_cast<guint64>(G_MAXINT)) return "G_MAXINT";
  return std::to_string(v);
}

// "type", "range", "default" and "changeable" as docs/element.md writes them.
std::vector<std::string> describe(GParamSpec* p) {
  std::string type = g_type_name(G_PARAM_SPEC_VALUE_TYPE(p));
  std::string range, def;
  if (G_IS_PARAM_SPEC_DOUBLE(p)) {
    auto* d = G_PARAM_SPEC_DOUBLE(p);
    range = format_double(d->minimum) + " .. " + format_double(d->maximum);
    def = format_double(d->default_value);
  } else if (G_IS_PARAM_SPEC_UINT(p)) {
    auto* u = G_PARAM_SPEC_UINT(p);
    range = format_unsigned(u->minimum) + " .. " + format_unsigned(u->maximum);
    def = format_unsigned(u->default_value);
  } else if (G_IS_PARAM_SPEC_INT(p)) {
    auto* i = G_PARAM_SPEC_INT(p);
    range = std::to_string(i->minimum) + " .. " + std::to_string(i->maximum);
    def = std::to_string(i->default_value);
  } else if (G_IS_PARAM_SPEC_UINT64(p)) {
    auto* u = G_PARAM_SPEC_UINT64(p);
    range = format_unsigned(u->minimum) + " .. " + format_unsigned(u->maximum);
    def = format_unsigned(u->default_value);
  } else if (G_IS_PARAM_SPEC_BOOLEAN(p)) {
    def = G_PARAM_SPEC_BOOLEAN(p)->default_value ? "true" : "false";
  } else if (G_IS_PARAM_SPEC_STRING(p)) {
    const gchar* d = G_PARAM_SPEC_STRING(p)->default_value;
    def = d ? d : "NULL";
  } else if (G_IS_PARAM_SPEC_ENUM(p)) {
    type = "enum " + type;
    GEnumClass* k = G_PARAM_SPEC_ENUM(p)->enum_class;
    for (guint i = 0; i < k->n_values; ++i) {
      if (i) range += ", ";
      range += k->values[i].value_nick;
    }
    GEnumValue* v = g_enum_get_value(k, G_PARAM_SPEC_ENUM(p)->default_value);
    def = v ? v->value_nick : "?";
  }
  std::string changeable = (p->flags & G_PARAM_WRITABLE) == 0          ? "read-only"
                           : (p->flags & GST_PARAM_MUTABLE_PLAYING) != 0 ? "playing"
                                                                         : "ready";
  return {type, range, def, changeable};
}

// Rows of the "## Properties" part of the "# The `<element>` element" chapter.
std::map<std::string, std::vector<std::string>> documented_rows(const std::string& element) {
  std::map<std::string, std::vector<std::string>> rows;
  std::ifstream in(NAE_ELEMENT_DOC);
  EXPECT_TRUE(in.good()) << NAE_ELEMENT_DOC;
  const std::string chapter = "# The `" + element + "` element";
  std::string line;
  bool in_chapter = false, in_properties = false;
  while (std::getline(in, line)) {
    if (line.rfind("# ", 0) == 0) in_chapter = line == chapter;
    if (line.rfind("# ", 0) == 0 || line.rfind("## ", 0) == 0)
      in_properties = in_chapter && line == "## Properties";
    if (!in_properties || line.rfind("| `", 0) != 0) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line.substr(1));
    std::string col;
    while (std::getline(ss, col, '|')) cols.push_back(trim(col));
    EXPECT_GE(cols.size(), 6u) << line;
    if (cols.size() < 6) continue;
    const std::string name = cols[0].substr(1, cols[0].size() - 2);
    EXPECT_EQ(rows.count(name), 0u) << name << " documented twice";
    rows[name] = {cols[1], cols[2], cols[3], cols[4]};
  }
  return rows;
}

void check_element_docs(const char* element, std::size_t min_own) {
  nae_test::init_gstreamer();
  ASSERT_TRUE(nae_test::plugin_available());
  std::map<std::string, std::vector<std::string>> rows = documented_rows(element);

  GstElement* e = gst_element_factory_make(element, nullptr);
  ASSERT_NE(e, nullptr) << element;
  guint n = 0;
  GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
  std::size_t own = 0;
  for (guint i = 0; i < n; ++i) {
    GParamSpec* p = specs[i];
    if (p->owner_type != G_OBJECT_TYPE(e)) continue;  // name, parent, qos, num-buffers, ...
    ++own;
    auto it = rows.find(p->name);
    const std::vector<std::string> want = describe(p);
    if (it == rows.end()) {
      ADD_FAILURE() << element << " property " << p->name
                    << " is not documented in docs/element.md; add:\n| `" << p->name << "` | "
                    << want[0] << " | " << want[1] << " | " << want[2] << " | " << want[3]
                    << " | " << g_param_spec_get_blurb(p) << " |";
      continue;
    }
    EXPECT_EQ(it->second, want) << element << " " << p->name
                                << ": type/range/default/changeable differ; the row should read:\n| `"
                                << p->name << "` | " << want[0] << " | " << want[1] << " | "
                                << want[2] << " | " << want[3] << " | "
                                << g_param_spec_get_blurb(p) << " |";
    rows.erase(it);
  }
  g_free(specs);
  gst_object_unref(e);
  EXPECT_GE(own, min_own) << element;
  for (const auto& r : rows)
    ADD_FAILURE() << "docs/element.md documents " << element << " property " << r.first
                  << ", which does not exist";
}

TEST(ElementDocs, EveryPropertyDocumentedWithTypeRangeDefaultAndMutability) {
  check_element_docs("noiseawareae", 61);
}

TEST(ElementDocs, EveryCamsimsrcPropertyDocumented) { check_element_docs("camsimsrc", 19); }

}  // namespace
