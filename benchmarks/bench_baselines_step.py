"""Benchmark (not a test): one training step of each baseline vs a 1-layer LSTM(256) step, interleaved.

Run: ``python benchmarks/bench_baselines_step.py [batch=256] [repeats=3] [sizes=default|recipe] [systems=CaMN]``
(``systems`` comma-separated among CaMN, Trimodal, S2G, Habibie, or ``all``). ``default`` = the constructor defaults
(CaMN = BEAT's sizes); ``recipe`` = the widths the CPU recipes in recipes/ use. Steps are interleaved (LSTM, system,
LSTM, ...) and min / median wall times reported, so that load from other processes on the shared cores affects both
alike. T = 34 frames, 36266 audio samples, 42 audio features.

Measured on 2 CPU cores shared with other jobs (load 5-8; numbers vary a lot with the load):
- ``256 3 default CaMN``: CaMN (BEAT sizes, 14.8 M params) min 42.8 s / median 62.0 s per step, LSTM(256) min 0.149 s;
  a second run (``256 2``): CaMN min 71.0 s, LSTM min 1.87 s. The official CaMN takes ~13.4 s/step on such a machine
  unloaded; most of the step is the waveform encoder's backward (~20 s of conv backward at batch 64).
- ``64 3 recipe all``: CaMN 10.5 s (audio width 8), Trimodal 6.6 s, S2G 0.57 s, Habibie 0.35 s; LSTM(256) 0.27-0.33 s.
"""
import statistics
import sys
import time
import warnings

import torch

from hipkit.components.discriminator import ConvDiscriminator
from hipkit.systems.camn import CaMN
from hipkit.systems.habibie import Habibie
from hipkit.systems.s2g import S2G
from hipkit.systems.trimodal import Trimodal

warnings.filterwarnings("ignore")
torch.set_num_threads(2)
B = int(sys.argv[1]) if len(sys.argv) > 1 else 256
REPEATS = int(sys.argv[2]) if len(sys.argv) > 2 else 3
SIZES = sys.argv[3] if len(sys.argv) > 3 else "default"
WANTED = sys.argv[4] if len(sys.argv) > 4 else "CaMN"
T, S, DA, V = 34, 36266, 42, 512
RECIPE = {  # keep in step with recipes/*.yaml
    "CaMN": dict(hidden=128, layers=2, text_hidden=128, audio_channels=8),
    "Trimodal": dict(hidden=128, layers=2, text_hidden=128, audio_channels=8),
    "S2G": dict(width=128, depth=3),
    "Habibie": dict(width=128, layers=4),
}
torch.manual_seed(0)
batch = dict(pose=torch.randn(B, T, 141), positions=torch.randn(B, T, 47, 3) * 10, face=torch.randn(B, T, 51),
             audio=torch.randn(B, S) * 0.1, audio_features=torch.randn(B, T, DA), word=torch.randint(0, V, (B, T)),
             emotion=torch.randint(0, 8, (B, T)), semantic=torch.rand(B, T), speaker=torch.randint(0, 30, (B,)))


def sizes(name: str) -> dict:
    return RECIPE[name] if SIZES == "recipe" else {}


builders = {
    "CaMN": lambda: CaMN(V, **sizes("CaMN")),
    "Trimodal": lambda: Trimodal(V, adversarial_from_epoch=None, **sizes("Trimodal")),
    "S2G": lambda: S2G(DA, **sizes("S2G")),
    "Habibie": lambda: Habibie(DA, discriminator=ConvDiscriminator(condition_dim=DA), **sizes("Habibie")),
}
names = list(builders) if WANTED == "all" else WANTED.split(",")
lstm, head = torch.nn.LSTM(DA, 256, batch_first=True), torch.nn.Linear(256, 141)
lstm_opt = torch.optim.Adam([*lstm.parameters(), *head.parameters()])


def lstm_step():
    lstm_opt.zero_grad()
    (head(lstm(batch["audio_features"])[0]) - batch["pose"]).abs().mean().backward()
    lstm_opt.step()


def system_step(model, opt):
    def step():
        opt.zero_grad()
        model.losses(batch, model(batch), "train")["loss"].backward()
        opt.step()
    return step


print(f"batch {B} x {T}, sizes={SIZES}, {torch.get_num_threads()} threads", flush=True)
for name in names:
    model = builders[name]().train()
    step = system_step(model, model.configure_optimizers()[0])
    times = {"LSTM(256)": [], name: []}
    step(), lstm_step()
    for _ in range(REPEATS):
        for key, fn in (("LSTM(256)", lstm_step), (name, step)):
            start = time.perf_counter()
            fn()
            times[key].append(time.perf_counter() - start)
    params = sum(p.numel() for p in model.generator_parameters()) / 1e6
    lstm_min, own_min = min(times["LSTM(256)"]), min(times[name])
    print(f"{name:9s} {params:6.2f} M params: step min {own_min:.3f} s, median {statistics.median(times[name]):.3f} s"
          f" | LSTM(256) min {lstm_min:.3f} s | ratio (min) {own_min / lstm_min:.1f}", flush=True)
