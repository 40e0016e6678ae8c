"""Golden values for detector/tests/it/torch_golden.rs: PyTorch's CoPRE reference model
(shared/bench/torch_reference.py, the same class with small sizes) with every parameter set by a
formula both sides can compute, on formula inputs. Prints the prediction, the loss and a few
gradients. Run: python3 detector/tests/it/torch_golden.py (torch 2.x, CPU)."""
import math, struct, torch, torch.nn as nn

J, L, H, D, HEADS, FF = 1, 4, 2, 8, 2, 12
SX, SU = 3 * J, 2 * J
B = 2

class CoPRE(nn.Module):  # as in shared/bench/torch_reference.py, sizes as above
    def __init__(self):
        super().__init__()
        self.enc_in = nn.Linear(SX + SU, D)
        self.enc_pos = nn.Parameter(torch.zeros(L, D))
        self.dec_in = nn.Linear(SX + SU, D)
        self.dec_step = nn.Parameter(torch.zeros(H, D))
        self.tf = nn.Transformer(d_model=D, nhead=HEADS, num_encoder_layers=2, num_decoder_layers=2,
                                 dim_feedforward=FF, dropout=0.0, batch_first=True)
        self.out = nn.Linear(D, SX)
        self.register_buffer("mask", nn.Transformer.generate_square_subsequent_mask(H))

    def forward(self, xs, us, uf):
        src = self.enc_in(torch.cat([xs, us], -1)) + self.enc_pos
        anchor = xs[:, -1:, :].expand(-1, H, -1)
        tgt = self.dec_in(torch.cat([anchor, uf], -1)) + self.dec_step
        y = self.tf(src, tgt, tgt_mask=self.mask, tgt_is_causal=True)
        return anchor + self.out(y)

def value(name, i):
    v = math.sin(0.37 * i + 0.11 * sum(name.encode()))
    # Layer-norm gains near 1, so that gradients reach the encoder with healthy magnitudes.
    return 1.0 + 0.2 * v if "norm" in name and name.endswith(".weight") else 0.4 * v

def filled(n, a, b):
    return torch.tensor([math.sin(a * i + b) for i in range(n)], dtype=torch.float32)

m = CoPRE()
with torch.no_grad():
    for name, p in m.named_parameters():
        p.copy_(torch.tensor([value(name, i) for i in range(p.numel())], dtype=torch.float32).view_as(p))
xs = filled(B * L * SX, 0.5, 0.1).view(B, L, SX)
us = filled(B * L * SU, 0.3, 0.7).view(B, L, SU)
uf = filled(B * H * SU, 0.9, 0.2).view(B, H, SU)
y = 0.5 * filled(B * H * SX, 0.21, 1.3).view(B, H, SX)
m.train()
pred = m(xs, us, uf)
loss = ((pred - y) ** 2).mean()
loss.backward()
def short(v):
    """The shortest decimal that reads back as the same f32."""
    bits = struct.pack("<f", v)
    for digits in range(1, 10):
        text = f"{v:.{digits}g}"
        if struct.pack("<f", float(text)) == bits:
            return text if ("." in text or "e" in text) else text + ".0"
    return repr(v)

f = lambda t: ", ".join(short(float(v)) for v in t.flatten())
print(f"const PRED: [f32; {pred.numel()}] = [{f(pred.detach())}];")
print(f"const LOSS: f32 = {short(float(loss.detach()))};")
params = dict(m.named_parameters())
for name in ["enc_in.weight", "enc_pos", "dec_step", "tf.encoder.layers.0.self_attn.in_proj_weight",
             "tf.encoder.layers.1.linear1.bias", "tf.encoder.norm.weight",
             "tf.decoder.layers.0.self_attn.in_proj_bias", "tf.decoder.layers.1.multihead_attn.in_proj_weight",
             "tf.decoder.layers.1.norm3.bias", "out.weight"]:
    g = params[name].grad.flatten()[:6]
    print(f'    ("{name}", [{f(g)}]),')
print("const NAMES: &[(&str, &[usize])] = &[")
for name, p in m.named_parameters():
    print(f'    ("{name}", &{list(p.shape)}),')
print("];")
