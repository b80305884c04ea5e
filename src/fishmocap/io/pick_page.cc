#include "fishmocap/io/pick_page.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "fishmocap/io/html_text.h"
#include "fishmocap/util/base64.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

// pick_page.html, compiled in (fishmocap_embed_text in CMakeLists.txt).
extern const char* const kPickPageHtml;

void WritePickPage(const Image8& image, const std::string& image_name, const std::vector<TankCorner>& corners,
                   const TankPointPicks& start, const std::filesystem::path& output) {
  if (image.width <= 0 || image.height <= 0) FISHMOCAP_THROW(image_name << ": the image is empty");
  const std::vector<uint8_t> png = EncodePng(image);
  nlohmann::json corner_list = nlohmann::json::array();
  for (const TankCorner& corner : corners) {
    corner_list.push_back({{"name", corner.name}, {"description", corner.description}});
  }
  nlohmann::json points = nlohmann::json::object();
  for (const TankPointPick& pick : start.points) points[pick.name] = {pick.pixel.x(), pick.pixel.y()};
  const nlohmann::json data = {
      {"image", "data:image/png;base64," + Base64(std::string(png.begin(), png.end()))},
      {"image_name", image_name},
      {"width", image.width},
      {"height", image.height},
      {"corners", corner_list},
      {"points", points},
  };
  std::string page = kPickPageHtml;
  const std::string placeholder = "__FISHMOCAP_PICK_DATA__";
  const size_t at = page.find(placeholder);
  FISHMOCAP_CHECK(at != std::string::npos) << "pick_page.html has no data placeholder";
  page.replace(at, placeholder.size(), ScriptSafe(data.dump()));
  std::ofstream stream(output, std::ios::binary);
  if (!stream || !(stream << page)) FISHMOCAP_THROW(output.string() << ": cannot write the page");
}

}  // namespace fishmocap
