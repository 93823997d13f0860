# The paper's simulation setting: cassie.xml's own <option>, PGS with 50 iterations at 0.5 ms
# (2 kHz, 50 PD substeps per 40 Hz policy step). Every value is the schema's default
# (srbm/env/schema.py, SimConfig), so this option states nothing.
