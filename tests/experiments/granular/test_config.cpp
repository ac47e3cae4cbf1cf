// Flat TOML-subset configuration: parsing, overrides, typed access, round trip.
#include <catch2/catch.hpp>

#include "experiments/granular/input_error.hpp"
#include "experiments/granular/config.hpp"

using namespace nscd;

TEST_CASE("config: parse, override, typed access and round trip", "[config]") {
  Config c;
  c.parse("# a comment\nparticles = 400\neta = 0.3   # trailing comment\nsolver = \"nsgs\"\nresume = false\n", "test.toml");
  c.set_from_argument("eta=0.5");
  CHECK(c.integer("particles", 1) == 400);
  CHECK(c.real("eta", 0.0) == 0.5);
  CHECK(c.text("solver", "x") == "nsgs");
  CHECK(c.boolean("resume", true) == false);
  CHECK(c.real("sigma0", 1e4) == 1e4);  // default recorded
  CHECK(c.unused_keys().empty());
  Config back;
  back.parse(c.to_toml(), "round-trip");
  CHECK(back.real("sigma0", 0.0) == 1e4);
  CHECK(back.text("solver", "") == "nsgs");
  CHECK(back.real("eta", 0.0) == 0.5);
}

TEST_CASE("config: bad input names the source and line or key", "[config]") {
  Config c;
  CHECK_THROWS_WITH(c.parse("a = 1\nbroken line\n", "f.toml"), Catch::Matchers::Contains("f.toml:2"));
  CHECK_THROWS_WITH(c.parse("[section]\n", "f.toml"), Catch::Matchers::Contains("sections"));
  CHECK_THROWS_WITH(c.parse("k = \"open\n", "f.toml"), Catch::Matchers::Contains("unterminated"));
  Config d;
  d.parse("eta = abc\nn = 1.5\nflag = yes\n", "g.toml");
  CHECK_THROWS_WITH(d.real("eta", 0.0), Catch::Matchers::Contains("eta"));
  CHECK_THROWS_WITH(d.integer("n", 0), Catch::Matchers::Contains("n"));
  CHECK_THROWS_WITH(d.boolean("flag", false), Catch::Matchers::Contains("flag"));
  Config e;
  e.parse("typo_key = 1\n", "h.toml");
  REQUIRE(e.unused_keys().size() == 1);
  CHECK(e.unused_keys()[0] == "typo_key");
  CHECK_THROWS_AS(e.read_file("/nonexistent/config.toml"), InputError);
}
