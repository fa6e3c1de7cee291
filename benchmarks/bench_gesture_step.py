"""Benchmark (not a test): one HIP gesture-stage training step (batch 256 x 34, default sizes) vs a 1-layer LSTM(256).

Run: ``python benchmarks/bench_gesture_step.py [audio_dim=64] [repeats=7]``. Steps are interleaved (LSTM, HIP, ...)
and min / median wall times reported, so that load from other processes on shared cores affects both alike.
"""
import statistics
import sys
import time
import warnings

import torch

warnings.filterwarnings("ignore")
torch.set_num_threads(2)
from hipkit.components.periodicity import PeriodicityDisentanglement
from hipkit.components.face import FaceGenerator
from hipkit.components.fusion import FusionNet
from hipkit.components.decoders import BodyDecoder, HandDecoder
from hipkit.components.enhancer import PeriodicEnhancer
from hipkit.systems.hip import HIP

B, T, DA, V = 256, 34, int(sys.argv[1]) if len(sys.argv) > 1 else 64, 5793
REPEATS = int(sys.argv[2]) if len(sys.argv) > 2 else 7
torch.manual_seed(0)
batch = dict(pose=torch.randn(B, T, 141), positions=torch.randn(B, T, 47, 3) * 10, face=torch.randn(B, T, 51),
             audio_features=torch.randn(B, T, DA), word=torch.randint(0, V, (B, T)),
             emotion=torch.randint(0, 8, (B, T)), semantic=torch.rand(B, T), speaker=torch.randint(0, 30, (B,)))
face = FaceGenerator(DA, V)
fusion = FusionNet(DA, V, face_dim=face.hidden)
model = HIP(fusion, BodyDecoder(fusion.out_dim), HandDecoder(fusion.out_dim), face, PeriodicityDisentanglement(),
            PeriodicEnhancer(fusion.out_dim))
opt = model.configure_optimizers()
model.train()
lstm, head = torch.nn.LSTM(DA, 256, batch_first=True), torch.nn.Linear(256, 141)
opt2 = torch.optim.Adam([*lstm.parameters(), *head.parameters()])


def hip_step():
    opt.zero_grad()
    model.losses(batch, model(batch))["loss"].backward()
    opt.step()


def lstm_step():
    opt2.zero_grad()
    (head(lstm(batch["audio_features"])[0]) - batch["pose"]).abs().mean().backward()
    opt2.step()


times = {"LSTM(256)": [], "HIP": []}
hip_step(), lstm_step()
for _ in range(REPEATS):
    for name, step in (("LSTM(256)", lstm_step), ("HIP", hip_step)):
        t0 = time.perf_counter()
        step()
        times[name].append(time.perf_counter() - t0)
trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
frozen = sum(p.numel() for p in model.parameters() if not p.requires_grad)
print(f"HIP default sizes, D_a={DA}, vocab {V}: trainable {trainable / 1e6:.2f} M, frozen {frozen / 1e6:.2f} M params")
for name, ts in times.items():
    print(f"{name} train step 256x34: min {min(ts):.3f} s, median {statistics.median(ts):.3f} s over {REPEATS}")
print(f"ratio HIP/LSTM: min {min(times['HIP']) / min(times['LSTM(256)']):.1f}, "
      f"median {statistics.median(times['HIP']) / statistics.median(times['LSTM(256)']):.1f}")
