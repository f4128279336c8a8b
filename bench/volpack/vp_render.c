/*
 * vp_render: the VolPack peer for bench/rc_bench.py.
 *
 * Loads a raw uint8 volume, classifies it once with a ramp opacity (0 at LO, 1 at
 * HI, linear between, 0 outside: octrender's `--preset ramp` over [LO, HI]),
 * renders the classified volume (shear-warp, vpRenderClassifiedVolume) with
 * VolPack's lookup-table Phong shading, times RUNS renders after WARMUP untimed
 * ones, writes the last image as a binary PGM, and prints one JSON object.
 *
 * The view and the lighting follow octrender's (lib/view/camera.h,
 * lib/shade/lighting.cpp):
 *   - the eye sits at (sin az cos el, cos az cos el, sin el) from the volume
 *     centre, z up; parallel projection; the volume's bounding sphere fits the
 *     smaller image side; spacing 1 (VolPack's voxels are cubes);
 *   - colour is grey = opacity (the ramp preset's colour), lit by two-sided Phong
 *     with ambient 0.15, diffuse 0.7, white specular 0.25, shininess 24 from four
 *     directional lights fixed to the viewer (a key light from the viewer, 0.6,
 *     and three fills, 0.25, tilted 40 degrees to upper left, upper right and
 *     below). VolPack's shading model is mixed from two materials: material 0
 *     (ambient + diffuse) weighted by the ramp, and material 1 (specular only)
 *     weighted 1, which gives rgb * (ambient + diffuse sum) + specular sum with
 *     rgb = ramp, as octrender does;
 *   - a ray stops at opacity 0.99 (octrender's early termination until issue 16;
 *     octrender now stops at 1 - 1/512, more work than VolPack's 0.99).
 * Differences that remain: VolPack samples once per slice along the major axis
 * and warps (octrender samples every voxel step along the ray, trilinearly),
 * uses central differences on 8-bit data with 13-bit quantised normals
 * (octrender: Zucker-Hummel), and gives a zero gradient ambient light only.
 *
 * Build: gcc -O2 -o vp_render vp_render.c -lvolpack -lm
 * Usage: vp_render --input FILE --dims X,Y,Z [--header BYTES] [--lo V] [--hi V]
 *                  [--size WxH] [--azimuth DEG] [--elevation DEG] [--runs N]
 *                  [--warmup N] [--min-opacity A] [--max-ray-opacity A]
 *                  [--no-shading] [-o OUT.pgm]
 * Exit codes: 0 success, 1 bad command line, 2 unusable input, 5 VolPack error.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <volpack.h>

/* One voxel as VolPack stores it before classification. The shading fields
   (normal, then density) come first: VolPack keeps the first shade-field-count
   fields in the classified volume, and the shader reads both. */
typedef struct {
  unsigned short normal;  /* encoded surface normal (vpNormalIndex) */
  unsigned char density;  /* the scalar value */
  unsigned char gradient; /* gradient magnitude (computed, unused) */
} Voxel;

enum { kNormalField = 0, kDensityField = 1, kGradientField = 2 };
enum { kFieldCount = 3, kShadeFieldCount = 2, kClassifyParamCount = 1 };
enum { kMaterials = 2 };

static const double kPi = 3.14159265358979323846;

typedef struct {
  const char* input;
  int dims[3];
  long header;
  double lo, hi;
  int width, height;
  double azimuth, elevation;
  int runs, warmup;
  double minOpacity, maxRayOpacity;
  int shading;
  const char* output;
} Args;

static void usage(FILE* out) {
  fprintf(out,
          "Usage: vp_render --input FILE --dims X,Y,Z [--header BYTES] [--lo V] [--hi V]\n"
          "                 [--size WxH] [--azimuth DEG] [--elevation DEG] [--runs N]\n"
          "                 [--warmup N] [--min-opacity A] [--max-ray-opacity A]\n"
          "                 [--no-shading] [-o OUT.pgm]\n"
          "Renders a raw uint8 volume with VolPack (classified volume, shear-warp) and\n"
          "prints the timings as JSON. Defaults: lo 0, hi 255, size 256x256, azimuth 30,\n"
          "elevation 20, runs 10, warmup 1, min-opacity 0, max-ray-opacity 0.99.\n");
}

static void die(int code, const char* what) {
  fprintf(stderr, "vp_render: %s\n", what);
  exit(code);
}

static void vpCheck(vpContext* vpc, vpResult r, const char* call) {
  if (r != VP_OK) {
    fprintf(stderr, "vp_render: %s failed: %s\n", call, vpGetErrorString(vpGetError(vpc)));
    exit(5);
  }
}

static double parseNumber(const char* flag, const char* text) {
  char* end = NULL;
  errno = 0;
  double v = strtod(text, &end);
  if (errno != 0 || end == text || *end != '\0' || !isfinite(v)) {
    fprintf(stderr, "vp_render: %s '%s': expected a number\n", flag, text);
    exit(1);
  }
  return v;
}

static void parseArgs(int argc, char** argv, Args* a) {
  memset(a, 0, sizeof(*a));
  a->lo = 0;
  a->hi = 255;
  a->width = a->height = 256;
  a->azimuth = 30;
  a->elevation = 20;
  a->runs = 10;
  a->warmup = 1;
  a->minOpacity = 0.0;
  a->maxRayOpacity = 0.99;
  a->shading = 1;
  a->output = "vp_render.pgm";
  for (int i = 1; i < argc; ++i) {
    const char* f = argv[i];
    if (!strcmp(f, "-h") || !strcmp(f, "--help")) {
      usage(stdout);
      exit(0);
    }
    if (!strcmp(f, "--no-shading")) {
      a->shading = 0;
      continue;
    }
    if (i + 1 >= argc) {
      fprintf(stderr, "vp_render: %s needs a value\n", f);
      exit(1);
    }
    const char* v = argv[++i];
    if (!strcmp(f, "--input")) {
      a->input = v;
    } else if (!strcmp(f, "--dims")) {
      if (sscanf(v, "%d,%d,%d", &a->dims[0], &a->dims[1], &a->dims[2]) != 3 &&
          sscanf(v, "%dx%dx%d", &a->dims[0], &a->dims[1], &a->dims[2]) != 3)
        die(1, "--dims: expected X,Y,Z");
    } else if (!strcmp(f, "--header")) {
      a->header = (long)parseNumber(f, v);
    } else if (!strcmp(f, "--lo")) {
      a->lo = parseNumber(f, v);
    } else if (!strcmp(f, "--hi")) {
      a->hi = parseNumber(f, v);
    } else if (!strcmp(f, "--size")) {
      if (sscanf(v, "%dx%d", &a->width, &a->height) != 2) die(1, "--size: expected WxH");
    } else if (!strcmp(f, "--azimuth")) {
      a->azimuth = parseNumber(f, v);
    } else if (!strcmp(f, "--elevation")) {
      a->elevation = parseNumber(f, v);
    } else if (!strcmp(f, "--runs")) {
      a->runs = (int)parseNumber(f, v);
    } else if (!strcmp(f, "--warmup")) {
      a->warmup = (int)parseNumber(f, v);
    } else if (!strcmp(f, "--min-opacity")) {
      a->minOpacity = parseNumber(f, v);
    } else if (!strcmp(f, "--max-ray-opacity")) {
      a->maxRayOpacity = parseNumber(f, v);
    } else if (!strcmp(f, "-o") || !strcmp(f, "--output")) {
      a->output = v;
    } else {
      fprintf(stderr, "vp_render: unknown option %s (see --help)\n", f);
      exit(1);
    }
  }
  if (!a->input) die(1, "--input is required");
  for (int k = 0; k < 3; ++k)
    if (a->dims[k] < 2 || a->dims[k] > VP_MAX_VOLUME_DIM)
      die(1, "--dims: each side must lie in 2..1024 (VolPack's VP_MAX_VOLUME_DIM)");
  if (a->header < 0) die(1, "--header must not be negative");
  if (!(a->lo < a->hi)) die(1, "--lo must be below --hi");
  if (a->width < 1 || a->height < 1 || a->width > 8192 || a->height > 8192)
    die(1, "--size: each side must lie in 1..8192");
  if (a->runs < 1 || a->warmup < 0) die(1, "--runs must be at least 1 and --warmup 0 or more");
  if (a->minOpacity < 0 || a->minOpacity >= 1) die(1, "--min-opacity must lie in [0, 1)");
  if (a->maxRayOpacity <= 0 || a->maxRayOpacity > 1) die(1, "--max-ray-opacity must lie in (0, 1]");
}

static double nowMs(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return 1e3 * (double)ts.tv_sec + 1e-6 * (double)ts.tv_nsec;
}

static double peakRssMiB(void) {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return (double)ru.ru_maxrss / 1024.0;
}

static int compareDoubles(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

static double median(const double* v, int n) {
  double* s = malloc(sizeof(double) * (size_t)n);
  memcpy(s, v, sizeof(double) * (size_t)n);
  qsort(s, (size_t)n, sizeof(double), compareDoubles);
  double m = n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
  free(s);
  return m;
}

static unsigned char* loadRaw(const Args* a, size_t count) {
  FILE* f = fopen(a->input, "rb");
  if (!f) {
    fprintf(stderr, "vp_render: %s: %s\n", a->input, strerror(errno));
    exit(2);
  }
  unsigned char* data = malloc(count);
  if (!data) die(2, "out of memory for the scalars");
  if (fseek(f, a->header, SEEK_SET) != 0 || fread(data, 1, count, f) != count) {
    fprintf(stderr, "vp_render: %s: fewer than %ld + %zu bytes (check --dims and --header)\n",
            a->input, a->header, count);
    exit(2);
  }
  fclose(f);
  return data;
}

/* The ramp over [lo, hi] at the integer value v: 0 outside, linear inside. */
static float rampAt(const Args* a, int v) {
  if (v < a->lo || v > a->hi) return 0.0f;
  return (float)((v - a->lo) / (a->hi - a->lo));
}

/* Writes rows top first: VolPack's image row 0 is the bottom of the view. */
static void writePgm(const char* path, const unsigned char* image, int w, int h) {
  FILE* f = fopen(path, "wb");
  if (!f) {
    fprintf(stderr, "vp_render: %s: %s\n", path, strerror(errno));
    exit(2);
  }
  fprintf(f, "P5\n%d %d\n255\n", w, h);
  for (int row = h - 1; row >= 0; --row) fwrite(image + (size_t)row * (size_t)w, 1, (size_t)w, f);
  if (fclose(f) != 0) {
    fprintf(stderr, "vp_render: cannot write %s\n", path);
    exit(2);
  }
}

/* octrender's camera as a VolPack model matrix (object -> eye). Object
   coordinates are VolPack's: voxel index i maps to (i - len/2) / maxdim. VolPack's
   eye frame is left-handed: x right, y up, z away from the viewer (vpWindow's near
   plane has the smaller z; vpShadeTable takes (0, 0, 1) as the viewing direction),
   so the rows are right, up and forward, as in octrender's view space. */
static void setView(vpContext* vpc, const Args* a) {
  const double az = a->azimuth * kPi / 180.0, el = a->elevation * kPi / 180.0;
  /* The eye sits at (sin az cos el, cos az cos el, sin el); forward is the opposite. */
  double forward[3] = {-sin(az) * cos(el), -cos(az) * cos(el), -sin(el)};
  double up[3] = {0, 0, 1};
  /* right = forward x up; up' = right x forward (octrender's makeViewGrid). */
  double right[3] = {forward[1] * up[2] - forward[2] * up[1],
                     forward[2] * up[0] - forward[0] * up[2],
                     forward[0] * up[1] - forward[1] * up[0]};
  double len = sqrt(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]);
  if (len < 1e-9) { /* straight down or up: any horizontal up */
    double alt[3] = {0, 1, 0};
    right[0] = forward[1] * alt[2] - forward[2] * alt[1];
    right[1] = forward[2] * alt[0] - forward[0] * alt[2];
    right[2] = forward[0] * alt[1] - forward[1] * alt[0];
    len = sqrt(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]);
  }
  for (int k = 0; k < 3; ++k) right[k] /= len;
  double upv[3] = {right[1] * forward[2] - right[2] * forward[1],
                   right[2] * forward[0] - right[0] * forward[2],
                   right[0] * forward[1] - right[1] * forward[0]};
  /* No translation: VolPack's prematrix centres the volume itself. (octrender's
     centre is at voxel (len-1)/2; shifting VolPack's by that half voxel made the
     grey difference to octrender's images slightly larger, not smaller, on
     brainsmall and ch2, so VolPack's own centring is kept.) */
  vpMatrix4 m;
  memset(m, 0, sizeof(m));
  for (int k = 0; k < 3; ++k) {
    m[0][k] = right[k];
    m[1][k] = upv[k];
    m[2][k] = forward[k];
  }
  m[3][3] = 1.0;
  vpCheck(vpc, vpCurrentMatrix(vpc, VP_MODEL), "vpCurrentMatrix");
  vpCheck(vpc, vpSetMatrix(vpc, m), "vpSetMatrix");
}

/* The lights of octrender's Lighting::paperDefault(), in eye coordinates. VolPack's
   light vector points from the light towards the scene, and vpShadeTable's half
   vector is light + viewing direction (0, 0, 1): both travel directions, so the
   half vector is the negated usual one, which two-sided lighting (|N.H|) does not
   mind. octrender lists the direction towards each light in its view space, which
   has VolPack's eye axes, so each light is its negation. */
static void setLighting(vpContext* vpc, const Args* a) {
  const double tilt = 40.0 * kPi / 180.0;
  const double side = sin(tilt), back = -cos(tilt), diagonal = side / sqrt(2.0);
  const double lights[4][4] = {{0.0, 0.0, -1.0, 0.6},
                               {-diagonal, diagonal, back, 0.25},
                               {diagonal, diagonal, back, 0.25},
                               {0.0, -side, back, 0.25}};
  for (int l = 0; l < 4; ++l) {
    vpCheck(
        vpc,
        vpSetLight(vpc, VP_LIGHT0 + l, VP_DIRECTION, -lights[l][0], -lights[l][1], -lights[l][2]),
        "vpSetLight");
    vpCheck(vpc, vpSetLight(vpc, VP_LIGHT0 + l, VP_COLOR, lights[l][3], lights[l][3], lights[l][3]),
            "vpSetLight");
    vpCheck(vpc, vpEnable(vpc, VP_LIGHT0 + l, a->shading), "vpEnable");
  }
  vpCheck(vpc, vpEnable(vpc, VP_LIGHT_BOTH_SIDES, 1), "vpEnable");
  /* Material 0: ambient and diffuse, weighted by the ramp. Unshaded: ambient 1. */
  const double ambient = a->shading ? 0.15 : 1.0, diffuse = a->shading ? 0.7 : 0.0;
  const double specular = a->shading ? 0.25 : 0.0;
  vpCheck(vpc,
          vpSetMaterial(vpc, VP_MATERIAL0, VP_AMBIENT, VP_BOTH_SIDES, ambient, ambient, ambient),
          "vpSetMaterial");
  vpCheck(vpc,
          vpSetMaterial(vpc, VP_MATERIAL0, VP_DIFFUSE, VP_BOTH_SIDES, diffuse, diffuse, diffuse),
          "vpSetMaterial");
  vpCheck(vpc, vpSetMaterial(vpc, VP_MATERIAL0, VP_SPECULAR, VP_BOTH_SIDES, 0, 0, 0),
          "vpSetMaterial");
  vpCheck(vpc, vpSetMaterial(vpc, VP_MATERIAL0, VP_SHINYNESS, VP_BOTH_SIDES, 24.0, 0, 0),
          "vpSetMaterial");
  /* Material 1: the white highlight only, weight 1. */
  vpCheck(vpc, vpSetMaterial(vpc, VP_MATERIAL1, VP_AMBIENT, VP_BOTH_SIDES, 0, 0, 0),
          "vpSetMaterial");
  vpCheck(vpc, vpSetMaterial(vpc, VP_MATERIAL1, VP_DIFFUSE, VP_BOTH_SIDES, 0, 0, 0),
          "vpSetMaterial");
  vpCheck(
      vpc,
      vpSetMaterial(vpc, VP_MATERIAL1, VP_SPECULAR, VP_BOTH_SIDES, specular, specular, specular),
      "vpSetMaterial");
  vpCheck(vpc, vpSetMaterial(vpc, VP_MATERIAL1, VP_SHINYNESS, VP_BOTH_SIDES, 24.0, 0, 0),
          "vpSetMaterial");
}

int main(int argc, char** argv) {
  Args a;
  parseArgs(argc, argv, &a);
  const int nx = a.dims[0], ny = a.dims[1], nz = a.dims[2];
  const size_t count = (size_t)nx * (size_t)ny * (size_t)nz;
  int maxdim = nx > ny ? nx : ny;
  if (nz > maxdim) maxdim = nz;

  double t = nowMs();
  unsigned char* scalars = loadRaw(&a, count);
  const double loadMs = nowMs() - t;

  vpContext* vpc = vpCreateContext();
  if (!vpc) die(5, "vpCreateContext failed");
  vpCheck(vpc, vpSetVolumeSize(vpc, nx, ny, nz), "vpSetVolumeSize");
  vpCheck(vpc,
          vpSetVoxelSize(vpc, sizeof(Voxel), kFieldCount, kShadeFieldCount, kClassifyParamCount),
          "vpSetVoxelSize");
  vpCheck(vpc,
          vpSetVoxelField(vpc, kNormalField, sizeof(unsigned short), offsetof(Voxel, normal),
                          VP_NORM_MAX),
          "vpSetVoxelField");
  vpCheck(vpc,
          vpSetVoxelField(vpc, kDensityField, sizeof(unsigned char), offsetof(Voxel, density),
                          VP_SCALAR_MAX),
          "vpSetVoxelField");
  vpCheck(vpc,
          vpSetVoxelField(vpc, kGradientField, sizeof(unsigned char), offsetof(Voxel, gradient),
                          VP_GRAD_MAX),
          "vpSetVoxelField");

  /* The voxel array, with normals and gradients from the scalars. */
  const size_t voxelBytes = count * sizeof(Voxel);
  Voxel* voxels = malloc(voxelBytes);
  if (!voxels) die(2, "out of memory for the voxel array");
  vpCheck(vpc,
          vpSetRawVoxels(vpc, voxels, (int)voxelBytes, sizeof(Voxel), nx * (int)sizeof(Voxel),
                         nx * ny * (int)sizeof(Voxel)),
          "vpSetRawVoxels");
  t = nowMs();
  vpCheck(vpc,
          vpVolumeNormals(vpc, scalars, (int)count, kDensityField, kGradientField, kNormalField),
          "vpVolumeNormals");
  const double normalsMs = nowMs() - t;

  /* Classification: opacity = ramp(density). */
  static float opacity[VP_SCALAR_MAX + 1];
  static float weights[VP_SCALAR_MAX + 1][kMaterials];
  for (int v = 0; v <= VP_SCALAR_MAX; ++v) {
    opacity[v] = rampAt(&a, v);
    weights[v][0] = opacity[v]; /* grey = opacity */
    weights[v][1] = 1.0f;       /* white highlight */
  }
  vpCheck(vpc, vpSetClassifierTable(vpc, 0, kDensityField, opacity, sizeof(opacity)),
          "vpSetClassifierTable");
  vpCheck(vpc, vpSetd(vpc, VP_MIN_VOXEL_OPACITY, a.minOpacity), "vpSetd");
  t = nowMs();
  vpCheck(vpc, vpClassifyVolume(vpc), "vpClassifyVolume");
  const double classifyMs = nowMs() - t;
  int sizes[3] = {0, 0, 0};
  vpGeti(vpc, VP_VIEW_X_SIZE, &sizes[0]);
  vpGeti(vpc, VP_VIEW_Y_SIZE, &sizes[1]);
  vpGeti(vpc, VP_VIEW_Z_SIZE, &sizes[2]);
  /* The classified volume is all the renderer needs from here on. */
  free(voxels);
  free(scalars);

  /* Shading: two materials mixed by the density (see the top comment). */
  static float shadeTable[VP_NORM_MAX + 1][kMaterials];
  vpCheck(vpc,
          vpSetLookupShader(vpc, 1, kMaterials, kNormalField, &shadeTable[0][0], sizeof(shadeTable),
                            kDensityField, &weights[0][0], sizeof(weights)),
          "vpSetLookupShader");
  vpCheck(vpc, vpCurrentMatrix(vpc, VP_MODEL), "vpCurrentMatrix");
  vpCheck(vpc, vpIdentityMatrix(vpc), "vpIdentityMatrix"); /* lights in eye coordinates */
  setLighting(vpc, &a);
  vpCheck(vpc, vpEnable(vpc, VP_DEPTH_CUE, 0), "vpEnable");
  vpCheck(vpc, vpSetd(vpc, VP_MAX_RAY_OPACITY, a.maxRayOpacity), "vpSetd");

  /* View: identity view matrix (the eye is the world), a window that fits the
     bounding sphere of the voxel boxes into the smaller image side. */
  const double diameter = sqrt((double)nx * nx + (double)ny * ny + (double)nz * nz) / maxdim;
  const int minSide = a.width < a.height ? a.width : a.height;
  const double pixel = diameter / minSide;
  const double hx = 0.5 * a.width * pixel, hy = 0.5 * a.height * pixel, hz = 0.5 * diameter + pixel;
  vpCheck(vpc, vpCurrentMatrix(vpc, VP_VIEW), "vpCurrentMatrix");
  vpCheck(vpc, vpIdentityMatrix(vpc), "vpIdentityMatrix");
  vpCheck(vpc, vpCurrentMatrix(vpc, VP_PROJECT), "vpCurrentMatrix");
  vpCheck(vpc, vpIdentityMatrix(vpc), "vpIdentityMatrix");
  vpCheck(vpc, vpWindow(vpc, VP_PARALLEL, -hx, hx, -hy, hy, -hz, hz), "vpWindow");
  setView(vpc, &a);

  unsigned char* image = calloc((size_t)a.width * (size_t)a.height, 1);
  if (!image) die(2, "out of memory for the image");
  vpCheck(vpc, vpSetImage(vpc, image, a.width, a.height, a.width, VP_LUMINANCE), "vpSetImage");

  /* Each render recomputes the shade table (the view fixes it) and renders. */
  double* frameMs = malloc(sizeof(double) * (size_t)a.runs);
  double* renderMs = malloc(sizeof(double) * (size_t)a.runs);
  for (int f = -a.warmup; f < a.runs; ++f) {
    const double t0 = nowMs();
    setView(vpc, &a);
    vpCheck(vpc, vpShadeTable(vpc), "vpShadeTable");
    const double t1 = nowMs();
    vpCheck(vpc, vpRenderClassifiedVolume(vpc), "vpRenderClassifiedVolume");
    const double t2 = nowMs();
    if (f >= 0) {
      frameMs[f] = t2 - t0;
      renderMs[f] = t2 - t1;
    }
  }
  writePgm(a.output, image, a.width, a.height);
  int axis = -1;
  vpGeti(vpc, VP_VIEW_AXIS, &axis);

  printf("{\"tool\": \"vp_render\", \"volpack\": \"%s\", \"input\": \"%s\", ", VP_VERSION, a.input);
  printf("\"dims\": [%d, %d, %d], \"lo\": %g, \"hi\": %g, ", nx, ny, nz, a.lo, a.hi);
  printf("\"size\": [%d, %d], \"azimuth\": %g, \"elevation\": %g, ", a.width, a.height, a.azimuth,
         a.elevation);
  printf("\"shading\": %s, \"min_opacity\": %g, \"max_ray_opacity\": %g, ",
         a.shading ? "true" : "false", a.minOpacity, a.maxRayOpacity);
  printf("\"load_ms\": %.3f, \"normals_ms\": %.3f, \"classify_ms\": %.3f, ", loadMs, normalsMs,
         classifyMs);
  printf("\"classified_bytes\": [%d, %d, %d], \"view_axis\": %d, ", sizes[0], sizes[1], sizes[2],
         axis);
  printf("\"runs\": %d, \"warmup\": %d, \"frame_ms\": [", a.runs, a.warmup);
  for (int f = 0; f < a.runs; ++f) printf("%s%.3f", f ? ", " : "", frameMs[f]);
  printf("], \"frame_ms_median\": %.3f, \"render_ms_median\": %.3f, ", median(frameMs, a.runs),
         median(renderMs, a.runs));
  printf("\"peak_rss_mib\": %.1f, \"image\": \"%s\"}\n", peakRssMiB(), a.output);

  free(frameMs);
  free(renderMs);
  free(image);
  vpDestroyContext(vpc);
  return 0;
}
