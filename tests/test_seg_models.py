"""EBLCNet blocks: GDNet's LCFI size, shapes, gradients, gradcheck, the edge band and the loss."""

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchvision")

import glassrs  # noqa: E402
from glassrs.seg.losses import IGNORE, dice_loss, eblcnet_loss, edge_band  # noqa: E402
from glassrs.seg.models import (  # noqa: E402
    LCFI,
    RDM,
    Backbone,
    EBLCNet,
    StageOutputs,
    count_parameters,
)


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)


def small(stages, output_stride=16, backbone="resnet18"):
    return EBLCNet(backbone, stages, width=32, skip=16, output_stride=output_stride)


def test_lcfi_has_gdnets_parameter_count():
    # GDNet's LCFI(256): 1,609,731 parameters
    assert count_parameters(LCFI(256)) == 1_609_731
    y = LCFI(256)(torch.rand(2, 256, 9, 11))
    assert y.shape == (2, 64, 9, 11)


def test_backbones_match_torchvision_sizes():
    # torchvision's published sizes with the 1000-class fc (2048·1000 + 1000, 512·1000 + 1000)
    assert count_parameters(Backbone("resnet50")) + 2_049_000 == 25_557_032
    assert count_parameters(Backbone("resnet18")) + 513_000 == 11_689_512


@pytest.mark.parametrize(
    ("name", "stride"),
    [
        ("resnet18", 8),
        ("resnet18", 16),
        ("resnet18", 32),
        ("resnet50", 8),
        ("mobilenet_v3_small", 16),
        ("mobilenet_v3_large", 32),
    ],
)
def test_backbone_output_stride(name, stride):
    f = Backbone(name, output_stride=stride).eval()(torch.rand(1, 3, 67, 83))
    # the stem and layer1 take 67 → 34 → 17, each later stride-2 stage halves (rounding up)
    assert f[0].shape[-2:] == (17, 21)
    size = {8: (9, 11), 16: (5, 6), 32: (3, 3)}[stride]
    assert f[3].shape[-2:] == size and f[1].shape[-2:] == (9, 11)


@pytest.mark.parametrize(("stages", "hw", "stride"), [(1, (64, 64), 8), (2, (97, 131), 16), (3, (75, 53), 8)])
def test_shapes(stages, hw, stride):
    m = small(stages, stride).eval()
    x = torch.rand(2, 3, *hw)
    with torch.no_grad():
        out = m(x)
        p = m.probability(x)
    assert len(out.final) == len(out.body) == len(out.edge) == stages
    for f, b, e in zip(out.final, out.body, out.edge, strict=True):
        assert f.shape == (2, 2, *hw) and b.shape == (2, 2, *hw) and e.shape == (2, 1, *hw)
    assert p.shape == (2, *hw) and float(p.min()) >= 0 and float(p.max()) <= 1


def test_resnet50_default_width_forward():
    m = EBLCNet("resnet50", 1).eval()
    with torch.no_grad():
        assert m.probability(torch.rand(1, 3, 49, 65)).shape == (1, 49, 65)


@pytest.mark.parametrize(
    ("stages", "backbone"), [(1, "resnet18"), (2, "resnet18"), (3, "resnet18"), (1, "mobilenet_v3_small")]
)
def test_gradients_reach_every_parameter(stages, backbone):
    m = small(stages, backbone=backbone).train()
    x = torch.rand(2, 3, 48, 48)
    mask = torch.zeros(2, 48, 48)
    mask[:, 10:30, 5:40] = 1
    loss, parts = eblcnet_loss(m(x), mask)
    loss.backward()
    assert len(parts) == 3 * stages
    for name, p in m.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
        # a convolution's bias right before a batch norm has a zero gradient by construction
        if p.ndim > 1:
            assert float(p.grad.abs().sum()) > 0, name


def test_lcfi_gradcheck_float64():
    m = LCFI(16).double().train()
    x = torch.rand(1, 16, 3, 4, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(m, (x,), eps=1e-6, atol=1e-5, fast_mode=True)


def test_rdm_splits_edge_and_body():
    m = RDM(width=32, skip=16, deep_channels=24).double()
    x = torch.rand(1, 32, 4, 5, dtype=torch.float64, requires_grad=True)
    low = torch.rand(1, 16, 8, 10, dtype=torch.float64)
    deep = torch.rand(1, 24, 4, 5, dtype=torch.float64)
    edge, body = m(x, low, deep)
    assert edge.shape == body.shape == (1, 32, 8, 10)
    assert torch.autograd.gradcheck(lambda t: m(t, low, deep), (x,), eps=1e-6, atol=1e-5, fast_mode=True)


def test_dice_loss_values_and_gradcheck():
    t = torch.zeros(2, 4, 4)
    t[:, :2] = 1
    assert float(dice_loss(t.clone(), t)) == 0.0
    # nothing predicted: 1 − 1 / (8 + 1) per image
    assert float(dice_loss(torch.zeros(2, 4, 4), t)) == pytest.approx(1 - 1 / 9)
    p = torch.rand(2, 5, 5, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda q: dice_loss(q, t.new_ones(2, 5, 5).double() * 0.5), (p,))
    assert torch.autograd.gradcheck(lambda q: dice_loss(q, (torch.arange(50).view(2, 5, 5) % 3 == 0)), (p,))


def test_edge_band_geometry():
    mask = torch.zeros(1, 40, 40)
    mask[0, 10:30, 10:30] = 1
    band = edge_band(mask, 8)[0]
    # the contour is the mask's outer ring (rows/cols 10 and 29); the band reaches 4 px from it
    assert band[10, 20] and band[20, 10] and band[29, 20]
    assert band[6, 20] and not band[5, 20]  # 4 px outside the top edge, then 5
    assert band[14, 20] and not band[15, 20]  # 4 px inside
    assert not band[20, 20] and not band[0, 0]
    # glass that fills the image has no contour along the image border
    assert not edge_band(torch.ones(1, 16, 16), 8).any()
    # width scales the band
    assert int(edge_band(mask, 2).sum()) < int(band.sum())


def test_loss_is_near_zero_for_perfect_logits():
    mask = torch.zeros(1, 32, 32)
    mask[0, 8:24, 4:28] = 1
    band = edge_band(mask, 8)
    big = 30.0
    two = torch.stack([(1 - mask) * big, mask * big], 1)
    edge = (band.float() * 2 - 1)[:, None] * big
    out = StageOutputs(final=[two, two], body=[two, two], edge=[edge, edge])
    loss, parts = eblcnet_loss(out, mask)
    assert float(loss) < 1e-6 and set(parts) == {
        f"{k}{i}" for k in ("body", "edge", "merged") for i in (1, 2)
    }
    # the body truth ignores the band: wrong logits there cost nothing
    body_bad = two.clone()
    body_bad[:, :, band[0]] = body_bad[:, :, band[0]].flip(1)
    _, parts2 = eblcnet_loss(StageOutputs([two], [body_bad], [edge]), mask)
    assert parts2["body1"] < 1e-6
    assert IGNORE == 255


def test_bad_arguments_are_input_errors():
    with pytest.raises(glassrs.InputError, match="stages"):
        EBLCNet("resnet18", 0)
    with pytest.raises(glassrs.InputError, match="backbone"):
        EBLCNet("vgg16", 1)
    with pytest.raises(glassrs.InputError, match="output_stride"):
        Backbone("resnet18", output_stride=4)
    with pytest.raises(glassrs.InputError, match="channels"):
        LCFI(20)
    with pytest.raises(glassrs.InputError, match=r"\(B, 3, H, W\)"):
        small(1)(torch.rand(1, 4, 32, 32))
    with pytest.raises(glassrs.InputError, match="edge_width"):
        edge_band(torch.zeros(1, 8, 8), 0)


def test_pretrained_from_local_files(tmp_path):
    import torchvision

    ref = torchvision.models.resnet18(weights=None)
    state = ref.state_dict()
    torch.save(state, tmp_path / "r18.pth")
    from safetensors.torch import save_file

    save_file({k: v.contiguous() for k, v in state.items()}, str(tmp_path / "r18.safetensors"))
    for f in ("r18.pth", "r18.safetensors"):
        bb = Backbone("resnet18", pretrained=tmp_path / f)
        assert torch.equal(bb.stem[0].weight, ref.conv1.weight)
        assert torch.equal(bb.layer4[1].conv2.weight, ref.layer4[1].conv2.weight)
    with pytest.raises(glassrs.FormatError, match="resnet50"):
        Backbone("resnet50", pretrained=tmp_path / "r18.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a torch file")
    with pytest.raises(glassrs.FormatError, match="junk"):
        Backbone("resnet18", pretrained=tmp_path / "junk.pth")
    with pytest.raises(glassrs.SourceError, match="no such file"):
        Backbone("resnet18", pretrained=tmp_path / "absent.pth")
