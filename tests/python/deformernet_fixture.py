#!/usr/bin/python3
"""Test fixtures for tests/torchscript_import_test.cpp (Debian's python3-torch).

Writes into OUT_DIR:
  reference.pth    state dict of a PyTorch DeformerNet (single arm, reference sizes) written
                   here from the architecture description in docs/policy.md, seeded
  reference.bin    float32: current [4*1024] (channel-major), goal [3*1024], its output [9]
                   (translation mm + raw 6D) and its rotation matrix [9] (row-major)
  tiny.pt          a TorchScript module forward(current, goal) -> [B, 9]
  tiny.bin         float32: current [4*64], goal [3*64], output [9]
  bad.pt           a TorchScript module that returns [B, 4] (must be refused)
"""
import os
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F


def sqdist(a, b):  # a [B,N,3], b [B,M,3] -> [B,N,M]
    return ((a.unsqueeze(2) - b.unsqueeze(1)) ** 2).sum(-1)


def gather(points, idx):  # points [B,N,C], idx [B,...] -> [B,...,C]
    b = torch.arange(points.shape[0]).view(-1, *([1] * (idx.dim() - 1)))
    return points[b, idx]


def fps(xyz, count):
    B, N, _ = xyz.shape
    out = torch.zeros(B, count, dtype=torch.long)
    dist = torch.full((B, N), 1e10)
    far = torch.zeros(B, dtype=torch.long)
    bi = torch.arange(B)
    for i in range(count):
        out[:, i] = far
        c = xyz[bi, far].view(B, 1, 3)
        dist = torch.minimum(dist, ((xyz - c) ** 2).sum(-1))
        far = dist.max(-1)[1]
    return out


class ConvStack(nn.Module):
    """1x1 convolutions, each followed by GroupNorm(1) and ReLU."""

    def __init__(self, cin, channels):
        super().__init__()
        self.mlp_convs = nn.ModuleList()
        self.mlp_bns = nn.ModuleList()
        for c in channels:
            self.mlp_convs.append(nn.Conv2d(cin, c, 1))
            self.mlp_bns.append(nn.GroupNorm(1, c))
            cin = c

    def forward(self, x):
        for conv, bn in zip(self.mlp_convs, self.mlp_bns):
            x = F.relu(bn(conv(x)))
        return x


class SetAbstraction(ConvStack):
    def __init__(self, centres, neighbours, cin, c, bandwidth, group_all):
        super().__init__(cin, [c])
        self.weightnet = ConvStack(3, [8, 8, 16])
        self.linear = nn.Linear(16 * c, c)
        self.bn_linear = nn.GroupNorm(1, c)
        self.densitynet = ConvStack(1, [16, 8, 1])
        self.centres, self.neighbours, self.h, self.group_all = centres, neighbours, bandwidth, group_all

    def forward(self, xyz, feats):  # [B,N,3], [B,N,C]
        B, N, _ = xyz.shape
        dens = (torch.exp(-sqdist(xyz, xyz) / (2 * self.h * self.h)) / (2.5 * self.h)).mean(-1)
        inv = (1.0 / dens).unsqueeze(-1)  # [B,N,1]
        if self.group_all:
            centre = xyz.mean(1, keepdim=True)
            off = (xyz - centre).unsqueeze(1)  # [B,1,N,3]
            grouped = torch.cat([off, feats.unsqueeze(1)], -1)
            gd = inv.unsqueeze(1)
            S = 1
        else:
            S = self.centres
            centre = gather(xyz, fps(xyz, S))  # [B,S,3]
            idx = torch.topk(sqdist(centre, xyz), self.neighbours, -1, largest=False)[1]
            off = gather(xyz, idx) - centre.unsqueeze(2)  # [B,S,K,3]
            grouped = torch.cat([off, gather(feats, idx)], -1)
            gd = gather(inv, idx)  # [B,S,K,1]
        x = super().forward(grouped.permute(0, 3, 2, 1))  # [B,C,K,S]
        scale = gd / gd.max(2, keepdim=True)[0]
        x = x * self.densitynet(scale.permute(0, 3, 2, 1))
        w = self.weightnet(off.permute(0, 3, 2, 1))  # [B,16,K,S]
        x = torch.matmul(x.permute(0, 3, 1, 2), w.permute(0, 3, 2, 1)).reshape(B, S, -1)
        x = F.relu(self.bn_linear(self.linear(x).permute(0, 2, 1)))  # [B,C,S]
        return centre, x.permute(0, 2, 1)


class DeformerNet(nn.Module):
    def __init__(self):
        super().__init__()
        for suffix, cin in (("", 4), ("_g", 3)):
            setattr(self, "sa1" + suffix, SetAbstraction(512, 32, 3 + cin, 64, 0.1, False))
            setattr(self, "sa2" + suffix, SetAbstraction(128, 64, 3 + 64, 128, 0.2, False))
            setattr(self, "sa3" + suffix, SetAbstraction(1, 0, 3 + 128, 256, 0.4, True))
        self.fc1, self.bn1 = nn.Linear(512, 256), nn.GroupNorm(1, 256)
        self.fc3, self.bn3 = nn.Linear(256, 128), nn.GroupNorm(1, 128)
        self.fc4, self.bn4 = nn.Linear(128, 64), nn.GroupNorm(1, 64)
        self.fc5 = nn.Linear(64, 9)

    def tower(self, cloud, suffix):  # cloud [B,C,N]
        xyz = cloud[:, :3].permute(0, 2, 1)
        f = cloud.permute(0, 2, 1)
        for level in ("sa1", "sa2", "sa3"):
            xyz, f = getattr(self, level + suffix)(xyz, f)
        return f.reshape(cloud.shape[0], -1)

    def forward(self, current, goal):
        x = torch.cat([self.tower(current, ""), self.tower(goal, "_g")], -1)
        x = F.relu(self.bn1(self.fc1(x)))
        x = F.relu(self.bn3(self.fc3(x)))
        x = F.relu(self.bn4(self.fc4(x)))
        return self.fc5(x)


def rotation(six):
    x = six[:, 0:3] / six[:, 0:3].norm(dim=1, keepdim=True)
    z = torch.cross(x, six[:, 3:6], dim=1)
    z = z / z.norm(dim=1, keepdim=True)
    y = torch.cross(z, x, dim=1)
    return torch.stack([x, y, z], -1)


def slab(points, channels, gen):
    xyz = (torch.rand(3, points, generator=gen) - 0.5) * torch.tensor([[0.12], [0.08], [0.02]])
    cur = torch.zeros(channels, points)
    cur[:3] = xyz
    d = ((xyz - torch.tensor([[0.03], [0.0], [0.01]])) ** 2).sum(0)
    cur[3, torch.topk(d, min(50, points), largest=False)[1]] = 1.0
    goal = xyz.clone()
    goal[2] += 0.3 * xyz[0] ** 2 / 0.06
    return cur.unsqueeze(0), goal.unsqueeze(0)


class Tiny(nn.Module):
    """A small scripted member: per-point MLPs, max pooling, a linear head (mm + 6D)."""

    def __init__(self, outputs: int = 9):
        super().__init__()
        self.cur = nn.Conv1d(4, 16, 1)
        self.goal = nn.Conv1d(3, 16, 1)
        self.head = nn.Linear(32, outputs)

    def forward(self, current: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        a = torch.relu(self.cur(current)).max(2)[0]
        b = torch.relu(self.goal(goal)).max(2)[0]
        return self.head(torch.cat([a, b], 1)) * 10.0


def dump(path, tensors):
    with open(path, "wb") as f:
        for t in tensors:
            f.write(t.detach().contiguous().float().numpy().tobytes())


def main(out):
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(2022)
    gen = torch.Generator().manual_seed(7)
    net = DeformerNet().eval()
    # GroupNorm affine parameters away from 1/0 so that a mix-up of weight and bias shows.
    with torch.no_grad():
        for name, p in net.named_parameters():
            if ".mlp_bns." in name or "bn" in name.split(".")[-2]:
                p.add_(0.1 * torch.randn(p.shape, generator=gen))
    torch.save(net.state_dict(), os.path.join(out, "reference.pth"))
    cur, goal = slab(1024, 4, gen)
    with torch.no_grad():
        y = net(cur, goal)
    dump(os.path.join(out, "reference.bin"), [cur, goal, y, rotation(y[:, 3:9])])

    tiny = torch.jit.script(Tiny().eval())
    tiny.save(os.path.join(out, "tiny.pt"))
    cur, goal = slab(64, 4, gen)
    with torch.no_grad():
        y = tiny(cur, goal)
    dump(os.path.join(out, "tiny.bin"), [cur, goal, y])
    torch.jit.script(Tiny(4).eval()).save(os.path.join(out, "bad.pt"))


if __name__ == "__main__":
    main(sys.argv[1])
