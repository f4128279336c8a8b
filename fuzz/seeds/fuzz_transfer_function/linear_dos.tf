octvol-tf 1
interpolation linear
-1.5e3	0 0 0 0
+0.25 1 0.5 0 1 # ramp
1e9 1 1 1 0.5
