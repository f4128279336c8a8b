#include "lib/render/render_console.h"

#include <cstdarg>

namespace octvol {

void RenderConsole::print(const char* format, ...) const {
  if (!out) return;
  if (progress) progress->stepAside();
  va_list args;
  va_start(args, format);
  std::vfprintf(out, format, args);
  va_end(args);
}

void RenderConsole::tell(const std::string& text) const {
  if (!note) return;
  if (progress) progress->stepAside();
  note(text);
}

}  // namespace octvol
