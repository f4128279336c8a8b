// One DICOM file: its structure walked and checked, and the header values a volume
// needs, without GDCM. Internal to lib/volume/ (dicom_source.cpp).
//
// Why not GDCM for this: Debian's GDCM is built with assert() enabled, and its parser
// aborts the process on a truncated or damaged file (an element cut short, a broken
// meta header) instead of reporting it. So every file is walked here first, element
// by element, each length checked against the file's size, and GDCM only ever sees
// pixel fragments that were found whole (to decode the JPEG family; its RLE decoder
// reads out of bounds on a damaged stream, so RLE is decoded in dicom_source.cpp).
// The walk reads element headers and the few values it keeps; it skips every other
// value by its length, so a scan reads headers only, and pixel data is located, not read.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace octvol::dicom_detail {

// Bytes [offset, offset + bytes) of the file.
struct ByteRange {
  uint64_t offset = 0;
  uint64_t bytes = 0;
};

// What readDicomFile() found. Absent values are empty (strings, lists) or unset.
struct DicomFile {
  std::string path;
  std::string transferSyntax;  // (0002,0010) UID
  bool bigEndian = false;      // the data set's byte order (explicit VR big endian)
  bool encapsulated = false;   // pixel data in fragments (a compressed transfer syntax)

  std::string sopClass;                         // (0008,0016)
  std::string modality;                         // (0008,0060)
  std::string seriesDescription;                // (0008,103E)
  std::string seriesUid;                        // (0020,000E)
  std::string photometric;                      // (0028,0004)
  std::string rescaleType;                      // (0028,1054)
  std::optional<int64_t> instanceNumber;        // (0020,0013)
  std::optional<int64_t> numberOfFrames;        // (0028,0008)
  std::vector<double> position;                 // (0020,0032) ImagePositionPatient, 3 values
  std::vector<double> orientation;              // (0020,0037) ImageOrientationPatient, 6 values
  std::vector<double> pixelSpacing;             // (0028,0030) row spacing \ column spacing
  std::optional<double> sliceThickness;         // (0018,0050)
  std::optional<double> spacingBetweenSlices;   // (0018,0088)
  std::optional<double> rescaleIntercept;       // (0028,1052)
  std::optional<double> rescaleSlope;           // (0028,1053)
  std::optional<uint16_t> samplesPerPixel;      // (0028,0002)
  std::optional<uint16_t> rows;                 // (0028,0010)
  std::optional<uint16_t> columns;              // (0028,0011)
  std::optional<uint16_t> bitsAllocated;        // (0028,0100)
  std::optional<uint16_t> bitsStored;           // (0028,0101)
  std::optional<uint16_t> highBit;              // (0028,0102)
  std::optional<uint16_t> pixelRepresentation;  // (0028,0103)

  bool hasPixelData = false;         // (7FE0,0010) present
  ByteRange pixelData;               // native: the pixel bytes
  std::vector<ByteRange> fragments;  // encapsulated: the fragments after the offset table
};

// Reads the header of the file at `path` (a regular file; the caller has checked).
// Returns nullopt when it is not a DICOM file: no 128-byte preamble followed by
// "DICM" (old ACR-NEMA files without one are not read). Throws InputError naming the
// file and what is wrong when it is DICOM but damaged or truncated, or uses a transfer
// syntax that cannot be read (deflate, an unknown UID); IoError when it cannot be read.
std::optional<DicomFile> readDicomFile(const std::string& path);

}  // namespace octvol::dicom_detail
