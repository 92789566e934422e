#!/usr/bin/python3
"""The PyTorch twin of the toolkit's cooperative denoisers (denoiser.multihead, denoiser.intergen).

Built layer for layer from plugins/denoisers/cooperative/cooperative.cc and the two plugins, with
the same module and parameter names, so a toolkit checkpoint's weights load into it by name
(torch.jit.load reads the checkpoint's archive). It serves two ends: an independent
implementation that cross-checks the C++ network (`check`), and the PyTorch eager baseline that
`interact2ar bench compare` times against (`bench`).

  pytorch_twin.py check --checkpoint C --case CASE.npz [--perturb NAME] [--tolerance 1e-4]
      runs the twin on the inputs in CASE.npz (written by the toolkit, with its output) and
      prints {"max_abs_difference": ...}; exit 0 when within the tolerance, 1 when not.
      --perturb NAME adds noise of std 0.01 to one parameter first (the check must then fail; a
      constant would not do: the layer norms cancel a shift shared by every latent channel).
  pytorch_twin.py bench --checkpoint C --precision fp32|bf16 --threads N ... (every size given)
      prints one JSON line of timings; `interact2ar bench compare` runs it (see `bench` below).

Python only checks and compares here (Debian's python3-torch, the same 1.13 as libtorch).
"""
import argparse
import json
import math
import resource
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


def sinusoid(positions, dim):
    half = dim // 2
    freq = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / half)
    angle = positions.to(torch.float32).unsqueeze(-1) * freq
    out = torch.cat([torch.sin(angle), torch.cos(angle)], -1)
    if dim % 2 == 1:
        out = torch.cat([out, torch.zeros_like(out[..., :1])], -1)
    return out


class AdaLayerNorm(nn.Module):
    def __init__(self, dim, embedding):
        super().__init__()
        self.dim = dim
        self.modulation = nn.Linear(embedding, 2 * dim)

    def forward(self, x, embedding):
        shift, scale = self.modulation(F.silu(embedding)).unsqueeze(1).chunk(2, -1)
        return F.layer_norm(x, (self.dim,)) * (1 + scale) + shift


class Attention(nn.Module):
    def __init__(self, dim, heads):
        super().__init__()
        self.heads = heads
        self.q, self.k, self.v, self.out = (nn.Linear(dim, dim) for _ in range(4))

    def keys_values(self, source):
        Ns, Lk, d = source.shape
        H = self.heads
        return (self.k(source).view(Ns, 1, Lk, H, d // H).permute(0, 1, 3, 2, 4),
                self.v(source).view(Ns, 1, Lk, H, d // H).permute(0, 1, 3, 2, 4))

    def forward(self, query, source, allowed):
        return self.attend(query, self.keys_values(source), allowed)

    def attend(self, query, keys_values, allowed):
        K, V = keys_values
        N, Lq, d = query.shape
        Ns, Lk = K.shape[0], K.shape[3]
        G, H = N // Ns, self.heads
        dh = d // H
        Q = self.q(query).view(Ns, G, Lq, H, dh).permute(0, 1, 3, 2, 4)
        scores = torch.matmul(Q, K.transpose(-2, -1)) / math.sqrt(dh)
        if bool(allowed.all()):
            weights = torch.softmax(scores, -1)
        else:
            mask = allowed.view(Ns, G, 1, allowed.shape[1], Lk)
            weights = torch.softmax(scores.masked_fill(mask.logical_not(), -1e9), -1)
            weights = weights * mask.any(-1, keepdim=True).to(weights.dtype)
        return self.out(torch.matmul(weights, V).permute(0, 1, 3, 2, 4).reshape(N, Lq, d))


def others_of(t, P, dim):
    """Row (b, p) of t [B P, ...] replaced by every other person's rows of sample b, concatenated
    along dim: what person p's cross-attention reads."""
    index = torch.tensor([o for p in range(P) for o in range(P) if o != p], dtype=torch.long)
    rest = list(t.shape[1:])
    gathered = t.view(-1, P, *rest).index_select(1, index).view(-1, P, P - 1, *rest)
    shape = list(t.shape)
    shape[dim] *= P - 1
    return gathered.movedim(2, dim + 1).reshape(shape)


class CooperativeBlock(nn.Module):
    def __init__(self, dim, heads, ff, embedding):
        super().__init__()
        self.norm_self, self.norm_cross, self.norm_ff = (AdaLayerNorm(dim, embedding) for _ in range(3))
        self.self_attention, self.cross_attention = Attention(dim, heads), Attention(dim, heads)
        self.ff_in, self.ff_out = nn.Linear(dim, ff), nn.Linear(ff, dim)

    def forward(self, h, embedding, valid, prefix=None, keys_out=None):
        """prefix: (memory keys, memory valid [B, P, M]) that the attention also reaches (step-free
        memory); keys_out: a list this block's own (self, cross) keys and values are put in."""
        B, P, L, d = h.shape
        emb = embedding.repeat_interleave(P, 0)
        flat = h.reshape(B * P, L, d)
        a = self.norm_self(flat, emb)
        self_kv = self.self_attention.keys_values(a)
        own_valid = valid.reshape(B * P, 1, L)
        cross_kv = self.cross_attention.keys_values(self.norm_cross(flat, emb))
        if keys_out is not None:
            keys_out.append((self_kv, cross_kv))
        if prefix is not None:
            (memory_self, memory_cross), memory_valid = prefix
            M = memory_valid.shape[2]
            self_kv = tuple(torch.cat([m, o], 3) for m, o in zip(memory_self, self_kv))
            cross_kv = tuple(torch.cat([m, o], 3) for m, o in zip(memory_cross, cross_kv))
            own_valid = torch.cat([memory_valid.reshape(B * P, 1, M), own_valid], 2)
        x = flat + self.self_attention.attend(a, self_kv, own_valid)
        others = tuple(others_of(t, P, 3) for t in cross_kv)
        x = x + self.cross_attention.attend(self.norm_cross(x, emb), others, others_of(own_valid, P, 2))
        x = x + self.ff_out(F.gelu(self.ff_in(self.norm_ff(x, emb))))
        return x.view(B, P, L, d)


class CooperativeStack(nn.Module):
    def __init__(self, blocks, heads, latent, ff, embedding):
        super().__init__()
        self.blocks = nn.ModuleList(CooperativeBlock(latent, heads, ff, embedding) for _ in range(blocks))

    def forward(self, h, embedding, valid):
        h = h.float()  # the residual stream in fp32 (a head's input projection is bf16 under autocast)
        for block in self.blocks:
            h = block(h, embedding, valid)
        return h

    def memory_forward(self, h, memory_embedding, valid):
        """Step-free memory tokens through every block on their own: (output, each block's keys)."""
        keys = []
        h = h.float()
        for block in self.blocks:
            h = block(h, memory_embedding, valid, keys_out=keys)
        return h, keys

    def window_forward(self, h, embedding, valid, keys, memory_valid):
        h = h.float()
        for block, block_keys in zip(self.blocks, keys):
            h = block(h, embedding, valid, prefix=(block_keys, memory_valid))
        return h


def has_memory(x):
    return "memory" in x and x["memory"].shape[1] > 0


class Tokenizer(nn.Module):
    def __init__(self, features, latent, condition_dims, step_free):
        super().__init__()
        self.latent = latent
        self.input = nn.Linear(features, latent)
        self.condition = nn.Linear(condition_dims, latent)
        self.time_in, self.time_out = nn.Linear(latent, latent), nn.Linear(latent, latent)
        self.null_condition = nn.Parameter(torch.zeros(condition_dims))
        self.memory_marker = nn.Parameter(torch.zeros(latent))
        if step_free:
            self.memory_embedding = nn.Parameter(torch.zeros(latent))

    def window_tokens(self, x):
        x_t = x["x_t"]
        B, T, P, _ = x_t.shape
        h = self.input(x_t.permute(0, 2, 1, 3)) + sinusoid(torch.arange(T, dtype=torch.float32), self.latent)
        valid = x["frame_valid"].unsqueeze(1).expand(B, P, T) if "frame_valid" in x else torch.ones(B, P, T, dtype=torch.bool)
        return h, valid.contiguous()

    def memory_tokens(self, x):
        B, M, P, _ = x["memory"].shape
        m = self.input(x["memory"].permute(0, 2, 1, 3)) + sinusoid(x["memory_offsets"], self.latent).unsqueeze(1) + self.memory_marker
        return m, x["memory_valid"].unsqueeze(1).expand(B, P, M).contiguous()

    def forward(self, x):
        """Per-step memory: memory tokens before the window's, and the step-and-text embedding."""
        h, valid = self.window_tokens(x)
        if has_memory(x):
            m, memory_valid = self.memory_tokens(x)
            h, valid = torch.cat([m, h], 2), torch.cat([memory_valid, valid], 2)
        return h, valid, self.embedding(x)

    def embedding(self, x):
        c = x["condition"]
        if "keep_condition" in x:
            c = torch.where(x["keep_condition"].unsqueeze(1), c, self.null_condition.unsqueeze(0).expand_as(c))
        return self.time_out(F.silu(self.time_in(sinusoid(x["timesteps"], self.latent)))) + self.condition(c)

    def memory_embedding_for(self, batch):
        return self.memory_embedding.unsqueeze(0).expand(batch, self.latent)


INPUT_SKIP_SCALE = 10.0  # the gain of "input_skip" is this times its linear layer


class OutputHead(nn.Module):
    def __init__(self, latent, embedding, out, input_skip=False):
        super().__init__()
        self.norm, self.proj = AdaLayerNorm(latent, embedding), nn.Linear(latent, out)
        self.skip = nn.Linear(embedding, out) if input_skip else None

    def forward(self, h, embedding, window, x_part):
        B, P, L, d = h.shape
        last = h[:, :, L - window:].reshape(B * P, window, d)
        emb = embedding.repeat_interleave(P, 0)
        y = self.proj(self.norm(last, emb))
        if self.skip is not None:
            gain = INPUT_SKIP_SCALE * self.skip(F.silu(emb)).unsqueeze(1)
            y = y + gain * x_part.permute(0, 2, 1, 3).reshape(B * P, window, -1).to(y.dtype)
        return y.view(B, P, window, -1).permute(0, 2, 1, 3)


FEATURES = 315
PARTS = (("trajectory", 9), ("body", 126), ("hands", 180))  # motion/representation.h's order, contiguous


def stack_of(config, prefix):
    return [config[prefix + key] for key in ("blocks", "heads", "latent", "ff")]


def step_free(config):
    return config.get("memory_conditioning", "per_step") == "step_free"


class MultiHeadDenoiser(nn.Module):
    def __init__(self, config):
        super().__init__()
        blocks, heads, e, ff = stack_of(config, "encoder_")
        self.step_free = step_free(config)
        self.tokenizer = Tokenizer(FEATURES, e, config["condition_dims"], self.step_free)
        self.encoder = CooperativeStack(blocks, heads, e, ff, e)
        for name, out in PARTS:
            b, h, d, f = stack_of(config, name + "_")
            setattr(self, name + "_in", nn.Linear(e, d))
            setattr(self, name + "_stack", CooperativeStack(b, h, d, f, e))
            setattr(self, name + "_out", OutputHead(d, e, out, config.get("input_skip", False)))

    def memory_of(self, x):
        """Step-free memory: (memory valid, the encoder's keys then each head's), from the memory alone."""
        h, valid = self.tokenizer.memory_tokens(x)
        embedding = self.tokenizer.memory_embedding_for(h.shape[0])
        latent, keys = self.encoder.memory_forward(h, embedding, valid)
        stacks = [keys]
        for name, _ in PARTS:
            stacks.append(getattr(self, name + "_stack").memory_forward(getattr(self, name + "_in")(latent), embedding, valid)[1])
        return valid, stacks

    def forward(self, x, memory=None):
        embedding = self.tokenizer.embedding(x)
        if self.step_free and has_memory(x):
            memory = memory or self.memory_of(x)
            h, valid = self.tokenizer.window_tokens(x)
            run = lambda stack, i, h: stack.window_forward(h, embedding, valid, memory[1][i], memory[0])
        else:
            h, valid, _ = self.tokenizer(x)
            run = lambda stack, i, h: stack(h, embedding, valid)
        latent = run(self.encoder, 0, h)
        window = x["x_t"].shape[1]
        parts, offset = [], 0
        for i, (name, size) in enumerate(PARTS):
            head = run(getattr(self, name + "_stack"), i + 1, getattr(self, name + "_in")(latent))
            parts.append(getattr(self, name + "_out")(head, embedding, window, x["x_t"][..., offset:offset + size]))
            offset += size
        return torch.cat(parts, -1)


class InterGenDenoiser(nn.Module):
    def __init__(self, config):
        super().__init__()
        blocks, heads, latent, ff = stack_of(config, "")
        self.step_free = step_free(config)
        self.tokenizer = Tokenizer(FEATURES, latent, config["condition_dims"], self.step_free)
        self.stack = CooperativeStack(blocks, heads, latent, ff, latent)
        self.output = OutputHead(latent, latent, FEATURES, config.get("input_skip", False))

    def memory_of(self, x):
        h, valid = self.tokenizer.memory_tokens(x)
        return valid, [self.stack.memory_forward(h, self.tokenizer.memory_embedding_for(h.shape[0]), valid)[1]]

    def forward(self, x, memory=None):
        embedding = self.tokenizer.embedding(x)
        if self.step_free and has_memory(x):
            memory = memory or self.memory_of(x)
            h, valid = self.tokenizer.window_tokens(x)
            h = self.stack.window_forward(h, embedding, valid, memory[1][0], memory[0])
        else:
            h, valid, _ = self.tokenizer(x)
            h = self.stack(h, embedding, valid)
        return self.output(h, embedding, x["x_t"].shape[1], x["x_t"])


TWINS = {"denoiser.multihead": MultiHeadDenoiser, "denoiser.intergen": InterGenDenoiser}


def load_twin(checkpoint):
    """The twin of the checkpoint's denoiser with its raw (not averaged) weights, in eval mode."""
    archive = torch.jit.load(checkpoint)
    config = json.loads(archive.config)["model"]["denoiser"]
    if config["type"] not in TWINS:
        sys.exit(f"pytorch_twin: {checkpoint}: no twin for {config['type']} (only {', '.join(TWINS)})")
    twin = TWINS[config["type"]](config)
    twin.load_state_dict({name: p.detach().clone() for name, p in archive.denoiser.named_parameters()}, strict=True)
    return twin.eval(), config


INPUTS = ("x_t", "timesteps", "condition", "keep_condition", "frame_valid", "memory", "memory_offsets", "memory_valid")


def check(args):
    twin, _ = load_twin(args.checkpoint)
    case = np.load(args.case)
    x = {k: torch.from_numpy(case[k]) for k in INPUTS if k in case.files}
    if args.perturb:
        torch.manual_seed(0)
        with torch.no_grad():
            p = dict(twin.named_parameters())[args.perturb]
            p.add_(0.01 * torch.randn_like(p))
    with torch.no_grad():
        output = twin(x)
    expected = torch.from_numpy(case["output"])
    difference = (output - expected).abs().max().item()
    print(json.dumps({"max_abs_difference": difference, "output_std": expected.std().item(), "tolerance": args.tolerance}))
    return 0 if difference <= args.tolerance else 1


def bench(args):
    """Forward, training step and guided autoregressive generation of the twin, as
    `interact2ar bench compare` measures the toolkit (it passes every size): the same shapes,
    threads and dtype, a warm-up before each timing. The training step's loss is the mean squared
    error of the x0 prediction on both sides (the toolkit's kinematic terms have no twin)."""
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    twin, config = load_twin(args.checkpoint)
    C = config["condition_dims"]
    bf16 = args.precision == "bf16"

    def window(B, T, M):
        x = {"x_t": torch.randn(B, T, 2, FEATURES), "timesteps": torch.randint(0, 1000, (B,)), "condition": torch.randn(B, C),
             "keep_condition": torch.ones(B, dtype=torch.bool)}
        if M > 0:
            x.update(memory=torch.randn(B, M, 2, FEATURES), memory_offsets=-torch.arange(M, 0, -1).repeat(B, 1),
                     memory_valid=torch.ones(B, M, dtype=torch.bool))
        return x

    def timed(body, repeats):
        body()  # warm-up: the optimizer's state, the allocator's pools, oneDNN's kernels
        start = time.perf_counter()
        for _ in range(repeats):
            body()
        return (time.perf_counter() - start) / repeats

    results = {"threads": args.threads, "precision": args.precision, "model": config["type"]}
    x = window(1, args.forward_frames, 0)
    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        results["forward_seconds"] = timed(lambda: twin(x), args.repeats)

    twin.train()
    optimizer = torch.optim.AdamW(twin.parameters(), lr=1e-4, weight_decay=2e-5)
    batch = window(args.train_batch, args.forward_frames, 0)
    target = torch.randn(args.train_batch, args.forward_frames, 2, FEATURES) * 0.1

    def train_step():
        optimizer.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = F.mse_loss(twin(batch).float(), target)
        loss.backward()
        optimizer.step()

    results["train_step_seconds"] = timed(train_step, args.train_repeats)
    twin.eval()

    # One window: DDIM steps with guidance, the conditional and unconditional halves in one
    # doubled batch, after the memory frames (deterministic DDIM, as the toolkit samples).
    steps = [int(t) for t in args.timesteps.split(",")]
    alpha_bars = dict(zip(steps, (float(a) for a in args.alpha_bars.split(","))))
    guided = window(2, args.window_frames, args.memory_frames)
    guided["keep_condition"] = torch.tensor([True, False])

    def generate_window():
        x_t = torch.randn(1, args.window_frames, 2, FEATURES)
        memory = twin.memory_of(guided) if twin.step_free else None  # step-free memory: once per window
        for k, t in enumerate(steps):
            guided["x_t"], guided["timesteps"] = torch.cat([x_t, x_t]), torch.full((2,), t)
            both = twin(guided, memory).float()
            x0 = both[1:] + args.guidance * (both[:1] - both[1:])
            ab, ab_prev = alpha_bars[t], alpha_bars[steps[k + 1]] if k + 1 < len(steps) else 1.0
            eps = (x_t - math.sqrt(ab) * x0) / math.sqrt(1 - ab)
            x_t = math.sqrt(ab_prev) * x0 + math.sqrt(1 - ab_prev) * eps

    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        seconds = timed(generate_window, args.repeats)
    results["window_seconds"] = seconds
    results["generated_frames_per_second"] = args.window_frames / seconds
    results["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(results))
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("check")
    c.add_argument("--checkpoint", required=True)
    c.add_argument("--case", required=True)
    c.add_argument("--perturb", default="")
    c.add_argument("--tolerance", type=float, default=1e-4)
    b = sub.add_parser("bench")
    b.add_argument("--checkpoint", required=True)
    b.add_argument("--precision", choices=("fp32", "bf16"), required=True)
    for name in ("threads", "repeats", "train-repeats", "forward-frames", "train-batch", "window-frames", "memory-frames"):
        b.add_argument("--" + name, type=int, required=True)
    b.add_argument("--guidance", type=float, required=True)
    b.add_argument("--timesteps", required=True, help="the DDIM steps of a window, comma-separated, from the toolkit's schedule")
    b.add_argument("--alpha-bars", required=True, help="the schedule's alpha_bar at those steps")
    args = parser.parse_args()
    return check(args) if args.command == "check" else bench(args)


if __name__ == "__main__":
    sys.exit(main())
