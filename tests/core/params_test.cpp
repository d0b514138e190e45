#include <gtest/gtest.h>

#include "pipeline/core/params.h"

using namespace sylva;

namespace {
struct Inner {
  double gain = 0.5;
  std::string mode = "low";
  template <class V> void visit(V& v) {
    v.field("gain", gain, "fBm gain", params::between(0, 1));
    v.field("mode", mode, "quality", params::one_of({"low", "high"}));
  }
};
struct Outer {
  int steps = 400;
  bool enabled = true;
  std::vector<double> list{1, 2};
  Inner inner;
  template <class V> void visit(V& v) {
    v.field("steps", steps, "steps", params::at_least(0));
    v.field("enabled", enabled, "on/off");
    v.field("list", list, "numbers");
    v.section("inner", inner, "inner section");
  }
};

InputError read_error(const std::string& yaml, std::vector<std::string> sets = {}) {
  YamlFile f = parse_yaml_text(yaml, "t.yaml");
  DiagnosticSink sink;
  params::Overrides ov;
  YAML::Node root = params::apply_overrides(f.root, sets, ov, sink);
  Outer o;
  params::Reader r(f.name, root, sink, "", &ov);
  o.visit(r);
  r.finish();
  EXPECT_FALSE(sink.empty());
  return InputError(sink.diagnostics());
}
}  // namespace

TEST(params, reads_values_and_keeps_defaults) {
  YamlFile f = parse_yaml_text("steps: 12\ninner:\n  gain: 0.25\n", "t.yaml");
  Outer o = params::read<Outer>(f.name, f.root);
  EXPECT_EQ(o.steps, 12);
  EXPECT_TRUE(o.enabled);
  EXPECT_DOUBLE_EQ(o.inner.gain, 0.25);
  EXPECT_EQ(o.inner.mode, "low");
}

TEST(params, unknown_key_suggests_nearest_with_location) {
  InputError e = read_error("steps: 3\ninner:\n  gian: 0.2\n");
  ASSERT_EQ(e.diagnostics().size(), 1u);
  EXPECT_EQ(e.diagnostics()[0].str(),
            "t.yaml:3:3: unknown key 'gian' in 'inner' (did you mean 'gain'?)");
}

TEST(params, all_errors_of_a_file_together) {
  InputError e = read_error("steps: lots\nenabled: maybe\ninner:\n  gain: 2\n  mode: mid\n");
  ASSERT_EQ(e.diagnostics().size(), 4u);
  EXPECT_EQ(e.diagnostics()[0].str(), "t.yaml:1:8: 'steps': expected an integer, found 'lots'");
  EXPECT_EQ(e.diagnostics()[1].str(), "t.yaml:2:10: 'enabled': expected true or false, found 'maybe'");
  EXPECT_EQ(e.diagnostics()[2].str(), "t.yaml:4:9: 'inner.gain': expected a value in [0, 1], found '2'");
  EXPECT_NE(e.diagnostics()[3].str().find("one of low, high"), std::string::npos);
}

TEST(params, range_constraint_and_type_errors) {
  InputError e = read_error("steps: -1\n");
  EXPECT_EQ(e.diagnostics()[0].str(), "t.yaml:1:8: 'steps': expected a value >= 0, found '-1'");
  InputError e2 = read_error("inner: 3\n");
  EXPECT_EQ(e2.diagnostics()[0].str(), "t.yaml:1:8: 'inner': expected a mapping, found a scalar");
}

TEST(params, set_overrides_apply_and_report_origin) {
  YamlFile f = parse_yaml_text("steps: 3\n", "t.yaml");
  DiagnosticSink sink;
  params::Overrides ov;
  YAML::Node root = params::apply_overrides(f.root, {"inner.gain=0.125", "list=[3, 4, 5]"}, ov, sink);
  ASSERT_TRUE(sink.empty());
  Outer o = params::read<Outer>(f.name, root, "", &ov);
  EXPECT_DOUBLE_EQ(o.inner.gain, 0.125);
  EXPECT_EQ(o.list, (std::vector<double>{3, 4, 5}));
  InputError e = read_error("steps: 3\n", {"inner.gian=0.1"});
  EXPECT_EQ(e.diagnostics()[0].str(),
            "--set inner.gian=0.1: unknown key 'gian' in 'inner' (did you mean 'gain'?)");
  InputError e2 = read_error("steps: 3\n", {"steps=abc"});
  EXPECT_EQ(e2.diagnostics()[0].str(), "--set steps=abc: 'steps': expected an integer, found 'abc'");
}

TEST(params, writer_round_trips_exactly) {
  Outer o;
  o.inner.gain = 0.1 + 0.2;  // not representable in short decimal
  o.list = {1e-300, -0.0, 3.5};
  params::YamlWriter w;
  o.visit(w);
  YamlFile f = parse_yaml_text(w.str(), "lock.yaml");
  Outer back = params::read<Outer>(f.name, f.root);
  EXPECT_EQ(back.inner.gain, o.inner.gain);
  EXPECT_EQ(back.list, o.list);
  EXPECT_EQ(params::canonical_text(back), params::canonical_text(o));
}

TEST(params, flattened_paths_and_help) {
  Outer o;
  auto entries = params::describe(o);
  ASSERT_EQ(entries.size(), 5u);
  EXPECT_EQ(entries[3].path, "inner.gain");
  EXPECT_EQ(entries[3].value, "0.5");
  EXPECT_EQ(entries[3].constraint, "in [0, 1]");
  std::string help = params::help_table(entries);
  EXPECT_NE(help.find("inner.mode"), std::string::npos);
  EXPECT_NE(params::markdown_table(entries).find("| `steps` | `400` | >= 0 | steps |"),
            std::string::npos);
}
