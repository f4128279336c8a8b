# Skin and bone for an 8-bit CT scan.
octvol-tf 1
interpolation quadratic

#  value   red  green blue  alpha
    40     0.90 0.60  0.50  0.00    # skin fades in
    60     0.90 0.60  0.50  0.05
    90     0.90 0.60  0.50  0.05
   140     0.95 0.92  0.84  0.00    # nothing between skin and bone
   160     0.95 0.92  0.84  0.90    # bone, nearly opaque
   255     1.00 1.00  1.00  0.90
