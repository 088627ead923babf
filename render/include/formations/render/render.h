#pragma once
/// @file
/// Umbrella header of the render library (Formations::render).
#include <formations/render/camera.h>
#include <formations/render/error.h>
#include <formations/render/font.h>
#include <formations/render/gl_context.h>
#include <formations/render/image.h>
#include <formations/render/plots.h>
#include <formations/render/png_sequence_writer.h>
#include <formations/render/progress.h>
#include <formations/render/renderer.h>
#include <formations/render/scene.h>
#include <formations/render/tool_result.h>
#include <formations/render/video.h>
