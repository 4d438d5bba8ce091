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
 ETIM .MIN : elapsed time
 SWOB .KN : weight on bit
 RPMA .RPM : rotary speed
 STOR .KN.M : torque
~Parameter information
 BIT_DIAMETER.in      1.378 : bit diameter
 CUTTERS     .          2   : cutters
 COMPLIANCE  .       medium : rig configuration
 RATED_RPM   .         300  : rated rpm
~A
1000.0 0.0 80.0 100.0 2.00
1000.1 0.5 81.0 100.0 2.10
1000.2 1.0 82.0 100.0 2.20
1000.3 1.5 83.0 100.0 2.30
1000.4 2.0 84.0 100.0 2.40
1000.5 2.5 85.0 100.0 2.50
1000.6 3.0 86.0 100.0 2.60
1000.7 3.5 87.0 100.0 2.70
