"""Limits on every file perception reads: size, node count, nesting, numbers, pixels.

A file past a limit is refused before it is parsed or decoded (or as soon as the parse reaches
the limit), with a :class:`~perception.errors.FileFormatError` naming the file, the line (and
column) and the limit, so that no input can make loading slow, exhaust memory or overflow the
interpreter's stack. Only regular files are read: a FIFO, a device such as ``/dev/zero``, a
socket or a folder given as a file is refused before anything is read from it (it is opened
without blocking and checked with ``fstat``). The values are generous for real calibration,
pose, training and model files (see docs/perception.md, "Limits"); each is a module constant
that a caller may pass differently where a function takes it as an argument.
"""

from __future__ import annotations

# -- YAML: intrinsics, hand-eye and pose files ---------------------------------------------------
#: bytes of one YAML file (a 500-pose file is ~70 kB)
MAX_YAML_BYTES = 1 << 20
#: nodes of one document, counting each alias as the whole subtree it repeats (a 500-pose file
#: has 12 500; 20 000 nodes take ~0.2 s of CPU to read)
MAX_YAML_NODES = 20_000
#: nesting of sequences and mappings (the deepest perception file nests 5)
MAX_YAML_DEPTH = 32
#: characters of one scalar (a key, a number, a file name)
MAX_YAML_SCALAR_CHARS = 4096
#: digits of an integer (a 19-digit integer no longer fits an int64)
MAX_INT_DIGITS = 18

# -- CSV: robot poses and contact training data -----------------------------------------------
#: bytes of one CSV file
MAX_CSV_BYTES = 16 << 20
#: characters of one CSV line
MAX_CSV_LINE_CHARS = 4096
#: data rows of a contact training CSV (the same cap as ``train-contact --sim``)
MAX_CONTACT_SAMPLES = 20_000
#: poses in one robot-poses file (CSV or YAML), and images in one calibration folder (a
#: calibration uses 10-50)
MAX_POSES = 500

# -- numbers in every file ----------------------------------------------------------------------
#: largest magnitude of a number in a calibration, pose or training file (px, m, rad, N, N m):
#: beyond any physical value, and small enough that squares and products stay finite
MAX_ABS_VALUE = 1e6

# -- images -----------------------------------------------------------------------------------
#: bytes of one image file
MAX_IMAGE_BYTES = 256 << 20
#: pixels (width x height) an image header may claim: 50 Mpx, 150 MB decoded as BGR
MAX_IMAGE_PIXELS = 50_000_000
#: pixels of a tag template (a 34 x 24 mm tag at 10 px/mm is 340 x 240 = 0.08 Mpx)
MAX_TEMPLATE_PIXELS = 4_000_000
#: width or height in pixels (also the largest ``image_size_px`` of an intrinsics file)
MAX_IMAGE_SIDE_PX = 100_000
#: pixels of all the images of one calibration folder together (1 GB decoded grey)
MAX_FOLDER_PIXELS = 1_000_000_000
#: entries scanned in an image folder (files of any kind)
MAX_FOLDER_ENTRIES = 100_000

# -- contact-model files (skops: a zip archive) -------------------------------------------------
#: bytes of a model file (the shipped one is 27 kB)
MAX_MODEL_BYTES = 64 << 20
#: members of the archive
MAX_MODEL_MEMBERS = 1000
#: bytes of all the members uncompressed, as the archive declares them (zip bombs)
MAX_MODEL_UNCOMPRESSED_BYTES = 256 << 20
#: support vectors of a contact model (a model trained on MAX_CONTACT_SAMPLES has at most that many)
MAX_SUPPORT_VECTORS = MAX_CONTACT_SAMPLES
