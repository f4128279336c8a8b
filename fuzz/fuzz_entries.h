// The entry functions of the fuzz targets, one per input kind.
//
// Each entry takes arbitrary bytes, turns them into what a user could hand the
// tools (a file, a transfer-function text), and drives the library over it the way
// octbuild and octrender do. An entry returns normally when the library either
// succeeds or rejects the input with one of our error types (octvol::Error); any
// other exception escapes, and a crash or sanitizer report is a crash. They live in
// a library of their own so that the libFuzzer targets (fuzz/, OCTVOL_FUZZ) and the
// regression replay test (tests/fuzz/, every build) run exactly the same code.
//
// Entries write their files into one scratch folder per process, removed at exit;
// they are not thread-safe (libFuzzer and the replay call them one at a time).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace octvol::fuzz {

using Bytes = std::span<const uint8_t>;

// .octv bytes: open, walk every table, decode every brick.
void octvOpen(Bytes data);
// .octv bytes: open, load the bricks (values, aprons, flags, gradients) that the
// blocks of every selection read, through a small brick cache.
void blockExtract(Bytes data);
// .octv bytes: open, render a 16x16 image with the rc and reference paths.
void render(Bytes data);
// A 6-byte prefix saying dims, type, byte order and header size, then a raw file:
// import it and read every slab.
void rawImport(Bytes data);
// NIfTI-1 or NIfTI-2 bytes, read as .nii and as .nii.gz (a gzip stream as given,
// otherwise the bytes gzip-compressed here), and split into a .hdr/.img pair after
// the header (348 or 540 bytes, as sizeof_hdr says): import and read every slab.
void niftiImport(Bytes data);
// NRRD bytes, read as an attached .nrrd, and split at the header's blank line into
// input.nhdr and input.data (a header saying "data file: input.data" reads the
// rest as its detached voxels): import and read every slab.
void nrrdImport(Bytes data);
// TIFF bytes, read as one .tif file and as a two-file numbered series of two copies:
// import and read every slab.
void tiffImport(Bytes data);
// DICOM bytes, written as the one file of a folder and opened as a series: import it
// and read every slab.
void dicomImport(Bytes data);
// Transfer-function text: parse, then evaluate and tabulate.
void transferFunction(Bytes data);

struct Entry {
  std::string_view name;  // the fuzz target's name, e.g. "fuzz_octv_open"
  void (*run)(Bytes);
};
// Every entry, by target name.
std::span<const Entry> entries();
// nullptr when no entry has that name.
const Entry* findEntry(std::string_view name);

}  // namespace octvol::fuzz
