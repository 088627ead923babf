#pragma once
/// @file
/// Locating the HUD font at run time.
#include <string>

namespace formations::render {

/// Path of DejaVuSans.ttf: $FORMATIONS_FONT if set, else the usual Debian/Fedora/Arch font
/// folders. Throws RenderError listing every path tried.
std::string findDefaultFont();

}  // namespace formations::render
