"""The README's validation table quotes numbers from committed summary files: each number of
its "ours" column must be in the file its row links to (to the digits the README gives), so
that a regenerated summary that moves a number makes this test fail instead of the README
drifting."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?:e-?\d+)?")


#: For each row of the README's table (by the start of its claim), the lines of its summary
#: file that hold its numbers; a new row needs its entry here.
LINES = {
    "MD diagram": r"fig5_md_diagram \| N_[c24] \|",
    "flux shares": r"eq10_flux_matrix \| c_(side|diagonal) \|",
    "capacity N_m": r"fig6_flux \| N_m \(fit\)",
    "iterative model": r"fig7_iterative \| MD grid points",
    "two traps at N = 4200": r"fig4_fillings \| MD final state",
    "clustering onset": r"criterion \| N_c \(one compartment",
    "soft against hard": r"soft_clusters \| (onset|four compartments)",
    "Eggers' demon": r"B = b N\^2 at MD's onset",
    "three compartments": r"model: clusters from the fold",
    "`Grains.paper`": r"score at eps = 0.85, mu = 0.3, beta0 = 0.35 \||best-scoring finalist",
    "speed against": r"^\| 4000 \|",
    "partitions 0 to 4 mm thick": r"thickness \| (0 mm|4 mm|thickness at which)",
    "binary mixtures in a box": r"mixture_kinetics \| (elastic|HCS)",
    "a driven binary mixture": r"soft_mixture \| (sizes|materials): (granular|flux)",
    "competitive clustering": r"ground_competitive \| cases the measured table",
    "a binary mixture in one compartment": r"mixture_segregation \| segregation index, the largest",
    "a binary mixture in the paper's cell": r"mixture_cell \| fractions where",
    "a granular clock": r"ground_clock \| (f = 3[05] Hz: period|Hopf point of the measured)",
    "Fig. 4's pairs": r"fig4_pairs \| (N = [34]200: diagonal pairs among the two-trap finals|memory)",
    "an outside code": r"outside_lammps \| Gamma = [48]: (mean height|kinetic energy|floor contacts)",
    "LAMMPS on rough grains": r"outside_lammps \| (the paper's cell|one compartment)",
    "LAMMPS on Eggers' box": r"outside_lammps \| Eggers' box",
}


def _rows():
    text = (ROOT / "README.md").read_text()
    section = text.split("## What is validated", 1)[1].split("\n## ", 1)[0]
    for line in section.splitlines():
        if line.startswith("|") and not line.startswith("|---") and not line.startswith("| claim"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            yield cells


def _appears(number: str, text: str) -> bool:
    digits = len(number.split(".")[1]) if "." in number and "e" not in number else 0
    value = float(number)
    return any(round(float(x), digits) == round(value, digits) for x in NUMBER.findall(text))


def test_every_quoted_number_is_in_its_summary_file():
    checked = 0
    for claim, ours, _, source in _rows():
        files = [ROOT / f for f in re.findall(r"\]\(([^)]+\.md)\)", source)]
        if not files:
            continue                       # a row whose source is a test: no number to copy
        key = [k for k in LINES if claim.startswith(k)]
        assert len(key) == 1, f"README row {claim!r}: say in LINES which lines of {source} hold it"
        text = "\n".join(line for f in files for line in f.read_text().splitlines()
                         if re.search(LINES[key[0]], line))
        assert text, f"README row {claim!r}: no line of {source} matches {LINES[key[0]]!r}"
        for number in NUMBER.findall(ours):
            if "." not in number and int(number) < 20:
                continue                   # counts in words ("11 of 13 N")
            assert _appears(number, text), f"README row {claim!r}: {number} is not in {source}"
            checked += 1
    assert checked >= 15
