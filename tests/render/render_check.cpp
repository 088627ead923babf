// Renders one synthetic frame for a visual check: render_check OUT.png [width height camera kind followers t]
#include <formations/render/camera.h>
#include <formations/render/png_sequence_writer.h>
#include <formations/render/renderer.h>

#include "test_scene.h"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

int main(int argc, char** argv) {
  using namespace formations::render;
  try {
    const std::string out = argc > 1 ? argv[1] : "/tmp/render_check.png";
    RendererOptions options;
    options.width = argc > 3 ? std::atoi(argv[2]) : 1280;
    options.height = argc > 3 ? std::atoi(argv[3]) : 720;
    const CameraOptions cameraOptions = parseCameraSpec(argc > 4 ? argv[4] : "follow");
    const VehicleKind kind = argc > 5 && std::string(argv[5]) == "aircraft" ? VehicleKind::kAircraft : VehicleKind::kCar;
    const int followers = argc > 6 ? std::atoi(argv[6]) : 5;
    const double t = argc > 7 ? std::atof(argv[7]) : 6.0;
    if (argc > 8) options.gl = parseGlBackend(argv[8]);
    Renderer renderer(options);
    Camera camera(cameraOptions);
    SceneSnapshot scene = test::makeScene(followers, t, kind);
    scene.vehicles[2].inContact = scene.vehicles[4 % scene.vehicles.size()].inContact = true;
    scene.contacts = 2;
    const CameraView& view = camera.update(scene, 0.0, static_cast<double>(options.width) / options.height);
    const Image image = renderer.render(scene, view);
    writePng(out, image);
    std::printf("%s: %dx%d, %s\n", out.c_str(), image.width, image.height, renderer.glDescription().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_check: %s\n", e.what());
    return 1;
  }
  return 0;
}
