# Run by pvbatch/pvpython (tests/interop/paraview_xdmf_test.sh): reads an XDMF
# sidecar with ParaView's XDMF reader and prints what it found, one "key value" a line.
import sys

from paraview.simple import XDMFReader

reader = XDMFReader(FileNames=[sys.argv[1]])
reader.UpdatePipeline()
info = reader.GetDataInformation()
print("points", info.GetNumberOfPoints())
array = reader.PointData["voxels"]
lo, hi = array.GetRange()
print("range", repr(lo), repr(hi))
print("bounds", " ".join(repr(b) for b in info.GetBounds()))
