"""Cuttings size distributions step by step: percent passing, D-values, fitted laws.

Usage::

    python examples/02_cuttings.py [CAMPAIGN_FOLDER]

Without a campaign folder, a small virtual-lab campaign is generated first.
"""
import sys
import tempfile
from pathlib import Path

from labdata.analysis.cuttings import characteristic_sizes, fit_all, percent_passing, sieve_table
from labdata.campaign import load_campaign


def main(argv):
    if argv:
        folder = Path(argv[0])
    else:
        from labdata.virtuallab import generate_campaign
        folder = Path(tempfile.mkdtemp()) / "campaign"
        generate_campaign(folder, seed=0, size="small", kinds=["sieve"])
    campaign = load_campaign(folder)

    # 1. Percent passing of each sample (ASTM D6913), with the mass balance.
    psds = [percent_passing(rec) for rec in campaign.by_kind("sieve")]
    for psd in psds:
        print(f"{psd.name}: sieved {psd.total_g:.2f} g of {psd.dry_mass_g:.2f} g "
              f"(loss {psd.mass_loss_pct:.2f} %)")
        print(psd.table[["aperture_um", "retained_g", "passing_pct"]].to_string(index=False))

    # 2. Characteristic sizes and the best of three distribution laws.
    for psd in psds:
        d = characteristic_sizes(psd)
        fits, best = fit_all(psd)
        print(f"{psd.name}: D50 = {d['d50_um']:.1f} um; best law {best}: "
              f"{fits[best].params} (R^2 {fits[best].r2:.4f})")

    # 3. One table for the whole campaign (what the report writes as sieve_samples.csv).
    table = sieve_table(psds)
    print(table[["sample", "compliance", "wob_kN", "d10_um", "d50_um", "d90_um", "cu",
                 "best_model"]].to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
