#include "svg_plot.hpp"

#include <catch2/catch.hpp>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "support/xml_check.hpp"

using ta::test::countOf;

TEST_CASE(
    "an SVG plot is well-formed, escapes its text and draws one element per point, bar and region "
    "cell") {
  ta::tools::SvgPlot plot("slope <deg> & \"area\"", "x 'label'", "y");
  plot.addPoints("flat", ta::tools::classColours()[0], {{1, 2}, {2, 3}, {3, 1}});
  plot.addPoints("hill", ta::tools::classColours()[1], {{4, 4}});
  plot.addBars("bars", "#999999", {{0, 1, 2}, {1, 2, 3}});
  ta::tools::ColourGrid grid;
  grid.x0 = 0, grid.y0 = 0, grid.dx = 2, grid.dy = 2, grid.nx = 2, grid.ny = 2;
  grid.cells = {0, 1, -1, 2};  // one cell left empty
  grid.colours = ta::tools::classColours();
  plot.addBackground(grid);
  plot.setNote("a < b");
  const std::string svg = plot.svg();
  const auto problem = ta::test::xmlProblem(svg);
  INFO(svg);
  CHECK_FALSE(problem.has_value());
  CHECK(countOf(svg, "<circle class=\"point\"") == 4);
  CHECK(countOf(svg, "<rect class=\"bar\"") == 2);
  CHECK(countOf(svg, "<rect class=\"region\"") == 3);
  CHECK(countOf(svg, "<g class=\"legend\">") == 3);
  CHECK_THAT(svg, Catch::Contains("slope &lt;deg&gt; &amp; &quot;area&quot;"));
}

TEST_CASE("the XML check used on report pictures rejects what is not well-formed") {
  CHECK_FALSE(ta::test::xmlProblem("<svg><g/></svg>").has_value());
  CHECK(ta::test::xmlProblem("<svg><g></svg>").has_value());
  CHECK(ta::test::xmlProblem("<svg a=b/>").has_value());
  CHECK(ta::test::xmlProblem("<svg>a & b</svg>").has_value());
  CHECK(ta::test::xmlProblem("<svg/><svg/>").has_value());
  CHECK(ta::test::xmlProblem("<svg a=\"<\"/>").has_value());
}

TEST_CASE(
    "the report draws each terrain class in the colour the web viewer does, from "
    "web/src/class_colours.json") {
  std::ifstream in(TA_CLASS_COLOURS_JSON);
  REQUIRE(in);
  const auto json = nlohmann::json::parse(std::string(std::istreambuf_iterator<char>(in), {}));
  REQUIRE(ta::tools::classColours().size() == 3);
  CHECK(ta::tools::classColours()[0] == json.at("flat").get<std::string>());
  CHECK(ta::tools::classColours()[1] == json.at("hill").get<std::string>());
  CHECK(ta::tools::classColours()[2] == json.at("obstacles").get<std::string>());
  CHECK(ta::tools::unclassifiedColour() == json.at("unclassified").get<std::string>());
}
