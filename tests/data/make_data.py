"""Regenerate the small text fixtures in this folder: ``python tests/data/make_data.py``.

The files are committed; this script documents how each was made (and broken).
"""
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
FS = 200.0


def w(name, text):
    p = HERE / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, newline="")


def main():
    t = np.arange(400) / FS
    x = 1.5 * np.sin(2 * np.pi * 7 * t)
    F = 15 + 2 * np.sin(2 * np.pi * 7 * t + 0.4)
    head = ("# element: spring\n# rings: 6\n# frequency_hz: 7\n# amplitude_mm: 1.5\n"
            "# preload_kn: 15\n# sample_rate_hz: 200\n# batch: B-07\n# temperature_c: 21.5\n"
            "# operator note\n")
    rows = "".join(f"{float(a)!r},{b:.6f},{c:.6f}\n" for a, b, c in zip(t, x, F))
    w("actuator_good.csv", head + "time_s,displacement_mm,force_kN\n" + rows)
    rows2 = "".join(f"{a * 1000:.1f},{b / 25.4:.8f},{c * 1000 / 4.4482216152605:.6f},"
                    f"{68 + i * 0.01:.2f}\n" for i, (a, b, c) in enumerate(zip(t, x, F)))
    w("actuator_lbf_in.csv", "# element: rubber\n# preload_lbf: 1000\n# amplitude_in: 0.05\n"
      "# frequency_hz: 7\n# sample_rate_hz: 200\n"
      "time_ms,displacement_in,force_lbf,temperature_F\n" + rows2)
    lines = (head + "time_s,displacement_mm,force_kN\n" + rows).splitlines(True)
    w("actuator_truncated.csv", "".join(lines[:-1]) + lines[-1].rsplit(",", 1)[0])
    bad = lines[:]
    bad[20] = ",".join(bad[20].split(",")[:2]) + ",12.3x\n"  # line 21
    w("actuator_bad_cell.csv", "".join(bad))
    w("actuator_unknown_unit.csv", head + "time_s,displacement_mm,force_lbs\n" + rows)
    w("actuator_missing_column.csv", head + "time_s,displacement_mm\n"
      + "".join(f"{float(a)!r},{b:.6f}\n" for a, b in zip(t, x)))
    w("actuator_rate_mismatch.csv", head.replace("sample_rate_hz: 200", "sample_rate_hz: 1000")
      + "time_s,displacement_mm,force_kN\n" + rows)
    w("actuator_bad_meta.csv", head.replace("preload_kn: 15", "preload_kn: heavy")
      + "time_s,displacement_mm,force_kN\n" + rows)
    miss = lines[:]
    for i in (15, 16):  # lines 16 and 17: empty force field
        miss[i] = ",".join(miss[i].split(",")[:2]) + ",\n"
    w("actuator_missing_values.csv", "".join(miss))
    w("empty.csv", "")
    w("only_metadata.csv", head)
    w("garbage.csv", np.random.default_rng(7).integers(0, 256, 400, dtype=np.uint8).tobytes())

    def lvm(dec, xcols, segs, names=("Displacement", "Force"), units=("mm", "kN")):
        def num(v):
            return f"{v:.6E}".replace(".", dec)
        out = ["LabVIEW Measurement\t\n", "Writer_Version\t2\n", "Reader_Version\t2\n",
               "Separator\tTab\n", f"Decimal_Separator\t{dec}\n", "Multi_Headings\tNo\n",
               f"X_Columns\t{xcols}\n", "Time_Pref\tRelative\n", "Operator\tlab\n",
               "Date\t2019/03/14\n", "Time\t10:22:01,5\n", "***End_of_Header***\t\n", "\t\n"]
        for t0, n in segs:
            tt = t0 + np.arange(n) / FS
            out += ["Channels\t2\t\n", f"Samples\t{n}\t{n}\t\n", "Date\t2019/03/14\t2019/03/14\t\n",
                    "Time\t10:22:01,5\t10:22:01,5\t\n", f"Y_Unit_Label\t{units[0]}\t{units[1]}\t\n",
                    "X_Dimension\tTime\tTime\t\n", f"X0\t{num(t0)}\t{num(t0)}\t\n",
                    f"Delta_X\t{num(1 / FS)}\t{num(1 / FS)}\t\n", "***End_of_Header***\t\n"]
            cols = (["X_Value"] if xcols != "No" else []) + list(names) + ["Comment"]
            out.append("\t".join(cols) + "\n")
            for a in tt:
                vals = ([num(a)] if xcols != "No" else []) + [
                    num(1.5 * np.sin(2 * np.pi * 7 * a)), num(15 + 2 * np.sin(2 * np.pi * 7 * a + 0.4))]
                out.append("\t".join(vals) + "\n")
            out.append("\n")
        return "".join(out)
    w("labview_comma_2seg.lvm", lvm(",", "One", [(0.0, 20), (0.1, 20)]))
    w("labview_noxcol.lvm", lvm(".", "No", [(0.0, 30)], names=("Displacement", "Load"),
                                 units=("in", "lbf")))
    w("labview_truncated.lvm", lvm(".", "One", [(0.0, 20)]).rstrip("\n").rsplit("\t", 1)[0] + "\n")

    tt = np.arange(30) * 0.5
    drows = "".join(f"{a},{0.05 * a * 60:.4f},{30 if a < 7.5 else 60},{300 - a:.2f},"
                    f"{4 + 0.01 * a:.3f},{0.01 * np.sin(a):.5f},14.7,2.0\n" for a in tt)
    w("drilloff_good.csv", "# bit_diameter_mm: 35\n# cutters: 2\n# compliance: strong\n"
      "# rated_rpm: 300\n# ucs_mpa: 46\n# run: run-03\n"
      "time_s,depth_mm,wob_kg,rpm,torque_Nm,vibration_mm,bhp_psi,flow_gpm\n" + drows)
    w("drilloff_no_depth.csv", "# run: r1\ntime_s,wob_kg\n0,30\n1,30\n2,30\n")
    las_head = """~Version information
 VERS.                 2.0 : CWLS LAS version 2.0
 WRAP.                  NO : One line per depth step
~Well information
 STRT.{iu}        {strt} : START
 STOP.{iu}        {stop} : STOP
 STEP.{iu}        {step} : STEP
 NULL.           -999.25 : NULL VALUE
 COMP.          TEST LAB : COMPANY
 WELL.            RUN-05 : WELL
 RIG .          BENCH-2  : RIG NAME
~Curve information
{curves}~Parameter information
 BIT_DIAMETER.in      1.378 : bit diameter
 CUTTERS     .          2   : cutters
 COMPLIANCE  .       medium : rig configuration
 RATED_RPM   .         300  : rated rpm
~A
"""
    curves_t = (" TIME .S  : elapsed time\n DBTM .FT : bit depth\n WOB  .KLBF : weight on bit\n"
                " RPM  .RPM : rotary speed\n TQA  .KFT.LBF : torque\n ROP  .FT/HR : rate of penetration\n"
                " SPPA .PSI : standpipe pressure\n MFIA .GAL/MIN : flow in\n GR   .GAPI : gamma ray\n")
    rows = [f"{i * 1.0:.1f} {100 + i * 0.01:.3f} {5.0 + 0.1 * i:.2f} {120 + i} 1.50 36.0 "
            f"{1500 + i} 250.0 {'-999.25' if i == 4 else '80.0'}" for i in range(10)]
    w("drilloff_time.las", las_head.format(iu="S", strt="0.0", stop="9.0", step="1.0",
                                           curves=curves_t) + "\n".join(rows) + "\n")
    curves_d = (" DEPT .M : depth\n ETIM .MIN : elapsed time\n SWOB .KN : weight on bit\n"
                " RPMA .RPM : rotary speed\n STOR .KN.M : torque\n")
    rows = [f"{1000 + i * 0.1:.1f} {i * 0.5:.1f} {80 + i:.1f} 100.0 {2.0 + 0.1 * i:.2f}"
            for i in range(8)]
    w("drilloff_depth_etim.las", las_head.format(iu="M", strt="1000.0", stop="1000.7",
                                                 step="0.1", curves=curves_d)
      + "\n".join(rows) + "\n")
    w("drilloff_truncated.las", las_head.format(iu="M", strt="1000.0", stop="1000.7",
                                                step="0.1", curves=curves_d)
      + "\n".join(rows[:-1] + ["1000.7 3.5 87.0"]) + "\n")
    curves_n = " DEPT .M : depth\n SWOB .KN : weight on bit\n RPMA .RPM : rotary speed\n"
    rows = [f"{1000 + i * 0.1:.1f} {80 + i:.1f} 100.0" for i in range(8)]
    w("drilloff_depth_notime.las", las_head.format(iu="M", strt="1000.0", stop="1000.7",
                                                   step="0.1", curves=curves_n)
      + "\n".join(rows) + "\n")
    sieve = ("aperture_um,retained_g\n2000,0.41\n850,2.10\n630,3.05\n590,1.20\n420,5.33\n"
             "300,6.02\n160,9.40\n75,7.11\n37,4.05\n0,3.20\n")  # sums to 41.87 g
    w("sieve_good.csv", "# sample: run-07\n# wob_kg: 294.32\n# compliance: medium\n"
      "# dry_mass_g: 41.87\n# run: run-07\n" + sieve)
    w("sieve_mass_loss.csv", "# sample: run-08\n# wob_kn: 2.9\n# compliance: rigid\n"
      "# dry_mass_g: 48.0\n" + sieve)
    w("notes.md", "not a record\n")


if __name__ == "__main__":
    main()
