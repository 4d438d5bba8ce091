~Version information
 VERS.                 2.0 : CWLS LAS version 2.0
 WRAP.                  NO : One line per depth step
~Well information
 STRT.S        0.0 : START
 STOP.S        9.0 : STOP
 STEP.S        1.0 : STEP
 NULL.           -999.25 : NULL VALUE
 COMP.          TEST LAB : COMPANY
 WELL.            RUN-05 : WELL
 RIG .          BENCH-2  : RIG NAME
~Curve information
 TIME .S  : elapsed time
 DBTM .FT : bit depth
 WOB  .KLBF : weight on bit
 RPM  .RPM : rotary speed
 TQA  .KFT.LBF : torque
 ROP  .FT/HR : rate of penetration
 SPPA .PSI : standpipe pressure
 MFIA .GAL/MIN : flow in
 GR   .GAPI : gamma ray
~Parameter information
 BIT_DIAMETER.in      1.378 : bit diameter
 CUTTERS     .          2   : cutters
 COMPLIANCE  .       medium : rig configuration
 RATED_RPM   .         300  : rated rpm
~A
0.0 100.000 5.00 120 1.50 36.0 1500 250.0 80.0
1.0 100.010 5.10 121 1.50 36.0 1501 250.0 80.0
2.0 100.020 5.20 122 1.50 36.0 1502 250.0 80.0
3.0 100.030 5.30 123 1.50 36.0 1503 250.0 80.0
4.0 100.040 5.40 124 1.50 36.0 1504 250.0 -999.25
5.0 100.050 5.50 125 1.50 36.0 1505 250.0 80.0
6.0 100.060 5.60 126 1.50 36.0 1506 250.0 80.0
7.0 100.070 5.70 127 1.50 36.0 1507 250.0 80.0
8.0 100.080 5.80 128 1.50 36.0 1508 250.0 80.0
9.0 100.090 5.90 129 1.50 36.0 1509 250.0 80.0
