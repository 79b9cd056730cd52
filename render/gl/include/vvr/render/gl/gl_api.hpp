#pragma once

// The one place that includes the OpenGL API. GLVND's libOpenGL.so exports the whole core
// profile, so no loader library is needed: the prototypes come from <GL/glcorearb.h>. Never
// include <GL/gl.h> or <GL/glext.h> beside it (they clash); include this header instead.
//
// GL calls are only valid on the thread that made an EglContext current (egl_context.hpp).

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>  // IWYU pragma: export
