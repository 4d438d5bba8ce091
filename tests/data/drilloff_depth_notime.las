~Version information
 VERS.                 2.0 : CWLS LAS version 2.0
 WRAP.                  NO : One line per depth step
~Well information
 STRT.M        1000.0 : START
 STOP.M        1000.7 : STOP
 STEP.M        0.1 : STEP
 NULL.           -999.25 : NULL VALUE
 COMP.          TEST LAB : COMPANY
 WELL.            RUN-05 : WELL
 RIG .          BENCH-2  : RIG NAME
~Curve information
 DEPT .M : depth
 SWOB .KN : weight on bit
 RPMA .RPM : rotary speed
~Parameter information
 BIT_DIAMETER.in      1.378 : bit diameter
 CUTTERS     .          2   : cutters
 COMPLIANCE  .       medium : rig configuration
 RATED_RPM   .         300  : rated rpm
~A
1000.0 80.0 100.0
1000.1 81.0 100.0
1000.2 82.0 100.0
1000.3 83.0 100.0
1000.4 84.0 100.0
1000.5 85.0 100.0
1000.6 86.0 100.0
1000.7 87.0 100.0
