#include "lib/tm/gl_backend.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <GL/osmesa.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/matrix.hpp>
#include <list>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "format/error.h"

namespace octvol {

namespace {

using Clock = std::chrono::steady_clock;

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 gridPos;
layout(location = 1) in vec3 texCoord;
uniform vec2 viewport;
out vec3 vTex;
flat out float vPlane;
void main() {
  vTex = texCoord;
  vPlane = gridPos.z;
  // Grid (i, j) is the centre of pixel (i, j): window coordinate i + 0.5.
  gl_Position = vec4((gridPos.xy + 0.5) * 2.0 / viewport - 1.0, 0.0, 1.0);
}
)";

// Keeps the samples of the block's half-open box (the raycaster's test, on the same
// grid expression), classifies (by texture, or from the interpolated value with the
// raycaster's table and arithmetic) and, when asked, shades as lib/shade/lighting.h
// does, on premultiplied colour.
const char* kFragmentShader = R"(#version 330 core
in vec3 vTex;
flat in float vPlane;
uniform sampler3D colourTex;
uniform sampler3D gradientTex;
uniform sampler1D tfTable;
uniform bool postClassify;
uniform float tfLo, tfScale, tfLast;
uniform vec3 base, ex, ey, ez;
uniform vec3 boxLo, boxHi;
uniform bool ownership;
uniform bool shading;
uniform int lightCount;
uniform vec3 lightDir[4];
uniform vec3 halfDir[4];
uniform float lightIntensity[4];
uniform float hasHalf[4];
uniform float ambient, diffuse, specular, shininess, depthCue;
uniform float kNear, kFar;
uniform mat3 viewFromGradient;
uniform float flatLimit;
uniform int clipCount;
uniform vec4 clipPlane[6];
uniform bool perspective;
uniform sampler2D rayOrigin, rayDir;
uniform vec3 texLo, texSize;
out vec4 fragColour;
void main() {
  vec3 tex = vTex;
  if (perspective) {
    // The raycaster's sample k = vPlane of this pixel's ray; the polygon only covers
    // the pixels, so the texture is read at that sample, and only the block owning
    // it draws it.
    ivec2 ij = ivec2(gl_FragCoord.xy);
    vec3 p = texelFetch(rayOrigin, ij, 0).xyz + vPlane * texelFetch(rayDir, ij, 0).xyz;
    if (any(lessThan(p, boxLo)) || any(greaterThanEqual(p, boxHi))) discard;
    for (int i = 0; i < clipCount; ++i)
      if (dot(clipPlane[i].xyz, p) + clipPlane[i].w < 0.0) discard;
    tex = (p - texLo) / texSize;
  } else if (ownership || clipCount > 0) {
    vec2 ij = floor(gl_FragCoord.xy);
    vec3 p = (base + ij.x * ex + ij.y * ey) + vPlane * ez;
    if (ownership && (any(lessThan(p, boxLo)) || any(greaterThanEqual(p, boxHi)))) discard;
    for (int i = 0; i < clipCount; ++i)
      if (dot(clipPlane[i].xyz, p) + clipPlane[i].w < 0.0) discard;
  }
  vec4 c;
  if (postClassify) {
    // Classifier::locate, alpha() and colour(), in the same float arithmetic.
    float x = (texture(colourTex, tex).r - tfLo) * tfScale;
    if (!(x >= 0.0) || x > tfLast) discard;
    int i = min(int(x), int(tfLast) - 1);
    float t = x - float(i);
    vec4 a = texelFetch(tfTable, i, 0), b = texelFetch(tfTable, i + 1, 0);
    float alpha = a.a + t * (b.a - a.a);
    if (alpha <= 0.0) discard;
    c = vec4((a.rgb + t * (b.rgb - a.rgb)) * alpha, alpha);
  } else {
    c = texture(colourTex, tex);
    if (c.a <= 0.0) discard;
  }
  if (shading) {
    vec3 g = viewFromGradient * texture(gradientTex, tex).xyz;
    float len2 = dot(g, g);
    float cue = 1.0 - depthCue * (vPlane - kNear) / (kFar - kNear);
    vec3 rgb;
    if (len2 < flatLimit) {
      rgb = c.rgb * (ambient + diffuse);
    } else {
      vec3 n = g * inversesqrt(len2);
      float d = 0.0, sp = 0.0;
      for (int i = 0; i < lightCount; ++i) {
        d += lightIntensity[i] * abs(dot(n, lightDir[i]));
        if (hasHalf[i] > 0.0) sp += lightIntensity[i] * pow(abs(dot(n, halfDir[i])), shininess);
      }
      rgb = c.rgb * (ambient + diffuse * d) + c.a * specular * sp;
    }
    c.rgb = rgb * cue;
  }
  fragColour = c;
}
)";

GLuint compile(GLenum kind, const char* source) {
  const GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetShaderInfoLog(s, sizeof(log), nullptr, log);
    throw std::runtime_error(std::string("OpenGL shader does not compile: ") + log);
  }
  return s;
}

struct Resident {
  uint32_t id;
  GLuint colour = 0, gradient = 0;
  uint32_t generation = 0;
  uint64_t bytes = 0;
};

}  // namespace

struct GlBackend::Impl {
  TextureFormat format;
  GLint colourFilter = GL_LINEAR;  // GL_NEAREST for a label map's colours
  uint64_t budget;
  OSMesaContext context = nullptr;
  std::vector<uint8_t> dummy = std::vector<uint8_t>(4);
  GLuint program = 0, vao = 0, vbo = 0, ibo = 0, fbo = 0, colourBuffer = 0, tfTexture = 0;
  GLuint rayTextures[2] = {0, 0};  // a perspective frame's ray origins and steps
  uint32_t width = 0, height = 0;
  bool shading = false;
  std::unordered_map<std::string, GLint> uniforms;
  // Most recently used at the front.
  std::list<Resident> lru;
  std::unordered_map<uint32_t, std::list<Resident>::iterator> resident;
  uint64_t residentBytes = 0;
  GlCounters counters;

  // Several backends may live in one process (and a renderer may move between
  // threads): every entry point that starts GL work makes this context current.
  void makeCurrent() {
    if (OSMesaGetCurrentContext() != context &&
        !OSMesaMakeCurrent(context, dummy.data(), GL_UNSIGNED_BYTE, 1, 1))
      throw std::runtime_error("OSMesa could not make its context current");
  }

  GLint uniform(const char* name) {
    auto it = uniforms.find(name);
    if (it != uniforms.end()) return it->second;
    const GLint at = glGetUniformLocation(program, name);
    uniforms.emplace(name, at);
    return at;
  }

  void evict(std::list<Resident>::iterator it) {
    const GLuint names[2] = {it->colour, it->gradient};
    glDeleteTextures(it->gradient ? 2 : 1, names);
    residentBytes -= it->bytes;
    resident.erase(it->id);
    lru.erase(it);
    ++counters.evictions;
  }

  GLuint makeTexture(const glm::ivec3& dims, GLint internal, GLenum layout, GLenum type,
                     const void* data, GLint filter = GL_LINEAR) {
    GLuint t = 0;
    glGenTextures(1, &t);
    glBindTexture(GL_TEXTURE_3D, t);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, filter);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, filter);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage3D(GL_TEXTURE_3D, 0, internal, dims.x, dims.y, dims.z, 0, layout, type, data);
    return t;
  }

  // A perspective frame's rays (SliceUniforms::rays) as two float textures, texel (i, j)
  // ray (i, j): the origins, then the directions.
  void uploadRays(const std::vector<float>& rays, uint32_t w, uint32_t h) {
    const size_t plane = size_t(w) * h * 3;
    OCTVOL_CHECK(rays.size() == 2 * plane);
    for (int t = 0; t < 2; ++t) {
      if (!rayTextures[t]) glGenTextures(1, &rayTextures[t]);
      glActiveTexture(GLenum(GL_TEXTURE3 + t));
      glBindTexture(GL_TEXTURE_2D, rayTextures[t]);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB32F, GLsizei(w), GLsizei(h), 0, GL_RGB, GL_FLOAT,
                   rays.data() + size_t(t) * plane);
    }
    if (glGetError() != GL_NO_ERROR) throw std::runtime_error("OpenGL ray textures failed");
  }

  void upload(Resident& r, const TextureSource& src, bool needGradient) {
    const auto t = Clock::now();
    const size_t texels = size_t(src.dims.x) * size_t(src.dims.y) * size_t(src.dims.z);
    if (r.colour == 0 || r.generation != src.generation) {
      if (r.colour) {
        glDeleteTextures(1, &r.colour);
        r.bytes -= texels * colourTexelBytes(format);
      }
      switch (format) {
        case TextureFormat::kRgba8:
          r.colour =
              makeTexture(src.dims, GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE, src.colour, colourFilter);
          break;
        case TextureFormat::kRgba16:
          r.colour = makeTexture(src.dims, GL_RGBA16, GL_RGBA, GL_UNSIGNED_SHORT, src.colour,
                                 colourFilter);
          break;
        case TextureFormat::kValue:
          r.colour = makeTexture(src.dims, GL_R32F, GL_RED, GL_FLOAT, src.colour);
          break;
      }
      r.generation = src.generation;
      r.bytes += texels * colourTexelBytes(format);
      ++counters.uploads;
    }
    if (needGradient && r.gradient == 0) {
      r.gradient = makeTexture(src.dims, GL_RGBA16F, GL_RGBA, GL_HALF_FLOAT, src.gradient);
      r.bytes += texels * kGradientTexelBytes;
      ++counters.uploads;
    }
    counters.uploadSeconds += std::chrono::duration<double>(Clock::now() - t).count();
  }
};

GlBackend::GlBackend(TextureFormat format, uint64_t budgetBytes, int threads, bool nearestColour)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.format = format;
  m.colourFilter = nearestColour ? GL_NEAREST : GL_LINEAR;
  m.budget = budgetBytes;
  // llvmpipe reads its thread count when its first context is made.
  if (threads > 0) setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  const int attributes[] = {OSMESA_FORMAT,
                            OSMESA_RGBA,
                            OSMESA_DEPTH_BITS,
                            0,
                            OSMESA_STENCIL_BITS,
                            0,
                            OSMESA_PROFILE,
                            OSMESA_CORE_PROFILE,
                            OSMESA_CONTEXT_MAJOR_VERSION,
                            3,
                            OSMESA_CONTEXT_MINOR_VERSION,
                            3,
                            0};
  m.context = OSMesaCreateContextAttribs(attributes, nullptr);
  if (!m.context)
    throw std::runtime_error(
        "OSMesa could not create an OpenGL 3.3 core context (is libosmesa6 with llvmpipe "
        "installed?)");
  if (!OSMesaMakeCurrent(m.context, m.dummy.data(), GL_UNSIGNED_BYTE, 1, 1)) {
    OSMesaDestroyContext(m.context);
    throw std::runtime_error("OSMesa could not make its context current");
  }
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader);
  const GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
  m.program = glCreateProgram();
  glAttachShader(m.program, vs);
  glAttachShader(m.program, fs);
  glLinkProgram(m.program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(m.program, GL_LINK_STATUS, &ok);
  if (!ok) throw std::runtime_error("OpenGL slicing program does not link");
  glUseProgram(m.program);
  glUniform1i(m.uniform("colourTex"), 0);
  glUniform1i(m.uniform("gradientTex"), 1);
  glUniform1i(m.uniform("tfTable"), 2);
  glUniform1i(m.uniform("rayOrigin"), 3);
  glUniform1i(m.uniform("rayDir"), 4);
  glUniform1i(m.uniform("postClassify"), format == TextureFormat::kValue ? 1 : 0);

  glGenVertexArrays(1, &m.vao);
  glBindVertexArray(m.vao);
  glGenBuffers(1, &m.vbo);
  glGenBuffers(1, &m.ibo);
  glBindBuffer(GL_ARRAY_BUFFER, m.vbo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ibo);
  glEnableVertexAttribArray(0);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  glEnable(GL_PRIMITIVE_RESTART);
  glPrimitiveRestartIndex(0xffffffffu);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // premultiplied "over", back to front
  glGenFramebuffers(1, &m.fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, m.fbo);
  if (glGetError() != GL_NO_ERROR) throw std::runtime_error("OpenGL setup failed");
}

GlBackend::~GlBackend() {
  Impl& m = *impl_;
  if (!m.context) return;
  if (OSMesaGetCurrentContext() != m.context &&
      !OSMesaMakeCurrent(m.context, m.dummy.data(), GL_UNSIGNED_BYTE, 1, 1)) {
    OSMesaDestroyContext(m.context);  // its objects go with it
    return;
  }
  while (!m.lru.empty()) m.evict(std::prev(m.lru.end()));
  glDeleteBuffers(1, &m.vbo);
  glDeleteBuffers(1, &m.ibo);
  glDeleteVertexArrays(1, &m.vao);
  glDeleteRenderbuffers(1, &m.colourBuffer);
  if (m.tfTexture) glDeleteTextures(1, &m.tfTexture);
  if (m.rayTextures[0]) glDeleteTextures(2, m.rayTextures);
  glDeleteFramebuffers(1, &m.fbo);
  glDeleteProgram(m.program);
  OSMesaDestroyContext(m.context);
}

void GlBackend::beginFrame(const SliceUniforms& u) {
  Impl& m = *impl_;
  m.makeCurrent();
  if (u.width != m.width || u.height != m.height) {
    if (m.colourBuffer) glDeleteRenderbuffers(1, &m.colourBuffer);
    glGenRenderbuffers(1, &m.colourBuffer);
    glBindRenderbuffer(GL_RENDERBUFFER, m.colourBuffer);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA32F, GLsizei(u.width), GLsizei(u.height));
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                              m.colourBuffer);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("OpenGL float framebuffer of " + std::to_string(u.width) + "x" +
                               std::to_string(u.height) + " is not supported");
    m.width = u.width;
    m.height = u.height;
  }
  glViewport(0, 0, GLsizei(u.width), GLsizei(u.height));
  glClearColor(0, 0, 0, 0);
  glClear(GL_COLOR_BUFFER_BIT);
  glUniform2f(m.uniform("viewport"), float(u.width), float(u.height));
  glUniform3fv(m.uniform("base"), 1, glm::value_ptr(u.base));
  glUniform3fv(m.uniform("ex"), 1, glm::value_ptr(u.ex));
  glUniform3fv(m.uniform("ey"), 1, glm::value_ptr(u.ey));
  glUniform3fv(m.uniform("ez"), 1, glm::value_ptr(u.ez));
  glUniform1i(m.uniform("ownership"), u.ownership ? 1 : 0);
  glUniform1i(m.uniform("perspective"), u.rays ? 1 : 0);
  if (u.rays) m.uploadRays(*u.rays, u.width, u.height);
  OCTVOL_CHECK(u.clip.size() <= 6);
  glUniform1i(m.uniform("clipCount"), GLint(u.clip.size()));
  if (!u.clip.empty())
    glUniform4fv(m.uniform("clipPlane"), GLsizei(u.clip.size()), glm::value_ptr(u.clip[0]));
  glUniform1i(m.uniform("shading"), u.shading ? 1 : 0);
  m.shading = u.shading;
  if (u.shading) {
    const Lighting& l = u.lighting;
    const int count = int(std::min(l.lights.size(), Lighting::kMaxLights));
    glm::vec3 dir[4]{}, half[4]{};
    float intensity[4] = {}, hasHalf[4] = {};
    for (int i = 0; i < count; ++i) {
      dir[i] = l.lights[size_t(i)].direction;
      intensity[i] = l.lights[size_t(i)].intensity;
      const glm::vec3 h = dir[i] + u.towardsViewer;
      hasHalf[i] = glm::dot(h, h) > 1e-12f ? 1.0f : 0.0f;
      half[i] = hasHalf[i] > 0 ? glm::normalize(h) : glm::vec3(0);
    }
    glUniform1i(m.uniform("lightCount"), count);
    glUniform3fv(m.uniform("lightDir"), 4, glm::value_ptr(dir[0]));
    glUniform3fv(m.uniform("halfDir"), 4, glm::value_ptr(half[0]));
    glUniform1fv(m.uniform("lightIntensity"), 4, intensity);
    glUniform1fv(m.uniform("hasHalf"), 4, hasHalf);
    glUniform1f(m.uniform("ambient"), l.ambient);
    glUniform1f(m.uniform("diffuse"), l.diffuse);
    glUniform1f(m.uniform("specular"), l.specular);
    glUniform1f(m.uniform("shininess"), l.shininess);
    glUniform1f(m.uniform("depthCue"), l.depthCue);
    glUniform1f(m.uniform("kNear"), u.kNear);
    glUniform1f(m.uniform("kFar"), u.kFar);
    glUniformMatrix3fv(m.uniform("viewFromGradient"), 1, GL_FALSE,
                       glm::value_ptr(u.viewFromGradient));
    glUniform1f(m.uniform("flatLimit"), u.flatLimit);
  }
}

void GlBackend::setClassification(const std::vector<float>& rgba, float lo, float scale,
                                  float last) {
  Impl& m = *impl_;
  m.makeCurrent();
  if (m.tfTexture) glDeleteTextures(1, &m.tfTexture);
  glGenTextures(1, &m.tfTexture);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_1D, m.tfTexture);
  glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  // An empty table still makes a complete texture; last < 0 discards every sample.
  const std::vector<float> none(8, 0.0f);
  const std::vector<float>& data = rgba.size() >= 8 ? rgba : none;
  glTexImage1D(GL_TEXTURE_1D, 0, GL_RGBA32F, GLsizei(data.size() / 4), 0, GL_RGBA, GL_FLOAT,
               data.data());
  glUniform1f(m.uniform("tfLo"), lo);
  glUniform1f(m.uniform("tfScale"), scale);
  glUniform1f(m.uniform("tfLast"), rgba.size() >= 8 ? last : -1.0f);
  if (glGetError() != GL_NO_ERROR)
    throw std::runtime_error("OpenGL transfer-function table failed");
}

void GlBackend::setGeometry(const std::vector<float>& vertices,
                            const std::vector<uint32_t>& indices) {
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(vertices.size() * sizeof(float)), vertices.data(),
               GL_STREAM_DRAW);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(indices.size() * sizeof(uint32_t)),
               indices.data(), GL_STREAM_DRAW);
}

void GlBackend::drawBlock(uint32_t id, const TextureSource& src, const glm::vec3& boxLo,
                          const glm::vec3& boxHi, uint32_t first, uint32_t count) {
  Impl& m = *impl_;
  auto found = m.resident.find(id);
  const bool needGradient = m.shading;
  Resident* r;
  if (found == m.resident.end() || found->second->generation != src.generation ||
      (needGradient && found->second->gradient == 0)) {
    // Make room, then upload what is missing.
    const size_t texels = size_t(src.dims.x) * size_t(src.dims.y) * size_t(src.dims.z);
    const uint64_t need =
        texels * (colourTexelBytes(m.format) + (needGradient ? kGradientTexelBytes : 0));
    if (found != m.resident.end()) {
      m.lru.splice(m.lru.begin(), m.lru, found->second);
    } else {
      m.lru.push_front(Resident{id});
      m.resident[id] = m.lru.begin();
    }
    r = &m.lru.front();
    const uint64_t have = r->bytes;
    while (m.budget && m.residentBytes - have + need > m.budget && m.lru.size() > 1)
      m.evict(std::prev(m.lru.end()));
    m.residentBytes -= have;
    m.upload(*r, src, needGradient);
    m.residentBytes += r->bytes;
  } else {
    m.lru.splice(m.lru.begin(), m.lru, found->second);
    r = &m.lru.front();
  }
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_3D, r->colour);
  ++m.counters.binds;
  if (needGradient) {
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_3D, r->gradient);
    ++m.counters.binds;
  }
  const glm::vec3 texSize(src.dims);
  glUniform3fv(m.uniform("texLo"), 1, glm::value_ptr(src.volumeLo));
  glUniform3fv(m.uniform("texSize"), 1, glm::value_ptr(texSize));
  glUniform3fv(m.uniform("boxLo"), 1, glm::value_ptr(boxLo));
  glUniform3fv(m.uniform("boxHi"), 1, glm::value_ptr(boxHi));
  glDrawElements(GL_TRIANGLE_FAN, GLsizei(count), GL_UNSIGNED_INT,
                 reinterpret_cast<const void*>(size_t(first) * sizeof(uint32_t)));
}

void GlBackend::finish() { glFinish(); }

void GlBackend::read(Image& image) {
  Impl& m = *impl_;
  if (image.width() != m.width || image.height() != m.height) image = Image(m.width, m.height);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  // Window row j is grid row j, the image's row j counted from the top.
  glReadPixels(0, 0, GLsizei(m.width), GLsizei(m.height), GL_RGBA, GL_FLOAT, image.data().data());
  if (glGetError() != GL_NO_ERROR)
    throw std::runtime_error("OpenGL failed while rendering the frame");
}

const GlCounters& GlBackend::counters() const { return impl_->counters; }
void GlBackend::resetCounters() { impl_->counters = GlCounters{}; }
uint64_t GlBackend::residentBytes() const { return impl_->residentBytes; }

}  // namespace octvol
