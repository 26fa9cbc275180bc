import torch

from model.nav.resnet import ResNet18


def test_stage_strides_and_channels():
    net = ResNet18(in_channels=1, width=8).eval()
    outs = net(torch.zeros(2, 1, 64, 64))
    assert [o.shape[1:] for o in outs] == [(8, 16, 16), (16, 8, 8), (32, 4, 4), (64, 2, 2)]


def test_original_width_has_resnet18_parameter_count():
    trunk = ResNet18(in_channels=3, width=64)
    # torchvision's resnet18 has 11,689,512 parameters, 513,000 of them in the classifier.
    assert sum(p.numel() for p in trunk.parameters()) == 11_689_512 - 513_000
