"""ns-3's side of the comparisons with ns-3 3.44's lr-wpan (the ``crosscheck`` extra): a C++ helper
run through ns-3's cppyy bindings that builds static nodes with an 802.15.4 2.4 GHz O-QPSK PHY and
unslotted CSMA/CA without acknowledgements on one spectrum channel (log-distance loss 40 dB at 1 m,
exponent 3, propagation at the speed of light), sends broadcasts at given instants and records
every reception.

Used by tools/ns3_crosscheck.py (delivery ratios against cosim's) and by ``cosim bench --workload
comm-sinr --compare-ns3`` (``speed_run``: the wall time per delivered packet, in a process of its
own: ``python -m cosim.runs.ns3_side N DURATION SEED``). Nothing else imports it; without ns-3
``ns3_helper`` raises SystemExit naming the extra.
"""

from __future__ import annotations

import json
import sys
import time

__all__ = ["HELPER", "ns3_helper", "ns3_available", "speed_run"]

_NS3 = None

HELPER = r"""
#include "ns3/core-module.h"
#include "ns3/network-module.h"
#include "ns3/mobility-module.h"
#include "ns3/propagation-module.h"
#include "ns3/spectrum-module.h"
#include "ns3/lr-wpan-module.h"
namespace xc {
using namespace ns3;
using namespace ns3::lrwpan;
std::vector<long> rx_me, rx_src, rx_seq;
std::vector<Ptr<WaveformGenerator>> held;  // jammers live as long as the run
NetDeviceContainer devs;
void Indication(int me, McpsDataIndicationParams params, Ptr<Packet> p) {
  uint8_t b[4] = {0, 0, 0, 0};
  p->CopyData(b, 4);
  uint8_t a[2];
  params.m_srcAddr.CopyTo(a);
  rx_me.push_back(me);
  rx_src.push_back(a[0] * 256 + a[1] - 1);
  rx_seq.push_back(b[0] | (b[1] << 8) | (b[2] << 16) | ((long)b[3] << 24));
}
void Send(Ptr<LrWpanNetDevice> dev, long seq, int payload) {
  std::vector<uint8_t> b(payload, 0);
  for (int k = 0; k < 4 && k < payload; k++) b[k] = (seq >> (8 * k)) & 0xff;
  McpsDataRequestParams params;
  params.m_dstPanId = 1;
  params.m_srcAddrMode = SHORT_ADDR;
  params.m_dstAddrMode = SHORT_ADDR;
  params.m_dstAddr = Mac16Address("ff:ff");
  params.m_msduHandle = 0;
  params.m_txOptions = TX_OPTION_NONE;
  dev->GetMac()->McpsDataRequest(params, Create<Packet>(b.data(), payload));
}
void Run(std::vector<double> xs, std::vector<double> ys, std::vector<std::vector<double>> times, int payload,
         double sensitivity, int cca_mode, double jx, double jy, double jdbm, bool jam, double jperiod, double stop,
         int seed) {
  rx_me.clear(); rx_src.clear(); rx_seq.clear(); held.clear();
  RngSeedManager::SetSeed(1);
  RngSeedManager::SetRun(seed);
  size_t n = xs.size();
  NodeContainer nodes;
  nodes.Create(n);
  Ptr<SingleModelSpectrumChannel> ch = CreateObject<SingleModelSpectrumChannel>();
  Ptr<LogDistancePropagationLossModel> loss = CreateObject<LogDistancePropagationLossModel>();
  loss->SetAttribute("Exponent", DoubleValue(3.0));
  loss->SetAttribute("ReferenceDistance", DoubleValue(1.0));
  loss->SetAttribute("ReferenceLoss", DoubleValue(40.0));
  ch->AddPropagationLossModel(loss);
  ch->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
  devs = NetDeviceContainer();
  for (size_t i = 0; i < n; i++) {
    Ptr<LrWpanNetDevice> dev = CreateObject<LrWpanNetDevice>();
    char addr[6];
    snprintf(addr, sizeof addr, "%02x:%02x", (unsigned)((i + 1) >> 8), (unsigned)((i + 1) & 0xff));
    dev->GetMac()->SetShortAddress(Mac16Address(addr));
    dev->SetChannel(ch);
    Ptr<ConstantPositionMobilityModel> m = CreateObject<ConstantPositionMobilityModel>();
    m->SetPosition(Vector(xs[i], ys[i], 0.0));
    dev->GetPhy()->SetMobility(m);
    nodes.Get(i)->AddDevice(dev);
    dev->GetPhy()->SetRxSensitivity(sensitivity);
    Ptr<PhyPibAttributes> pib = Create<PhyPibAttributes>();
    pib->phyCCAMode = cca_mode;
    dev->GetPhy()->PlmeSetAttributeRequest(phyCCAMode, pib);
    dev->GetMac()->SetPanId(1);
    dev->GetMac()->SetMcpsDataIndicationCallback(MakeBoundCallback(&Indication, (int)i));
    devs.Add(dev);
    for (size_t k = 0; k < times[i].size(); k++)
      Simulator::Schedule(Seconds(times[i][k]), &Send, dev, (long)k, payload);
  }
  if (jam) {
    Ptr<Node> jn = CreateObject<Node>();
    Ptr<ConstantPositionMobilityModel> m = CreateObject<ConstantPositionMobilityModel>();
    m->SetPosition(Vector(jx, jy, 0.0));
    jn->AggregateObject(m);
    Ptr<WaveformGenerator> w = CreateObject<WaveformGenerator>();
    w->SetChannel(ch);
    w->SetMobility(m);
    Ptr<NonCommunicatingNetDevice> jd = CreateObject<NonCommunicatingNetDevice>();
    jn->AddDevice(jd);
    w->SetDevice(jd);
    LrWpanSpectrumValueHelper psd;
    w->SetTxPowerSpectralDensity(psd.CreateTxPowerSpectralDensity(jdbm, 11));
    w->SetPeriod(Seconds(jperiod));
    w->SetDutyCycle(1.0);
    held.push_back(w);
    Simulator::Schedule(Seconds(0.0), &WaveformGenerator::Start, w);
  }
  Simulator::Stop(Seconds(stop));
  Simulator::Run();
  Simulator::Destroy();
}
}
"""


def ns3_available() -> bool:
    """Whether ns-3's Python bindings import (the ``crosscheck`` extra)."""
    import importlib.util

    return importlib.util.find_spec("ns") is not None and importlib.util.find_spec("cppyy") is not None


def ns3_helper():
    """The compiled helper (``xc``), built once per process."""
    global _NS3
    if _NS3 is None:
        try:
            from ns import ns  # noqa: F401  (loads ns-3's libraries and headers)
        except ImportError:
            raise SystemExit("ns-3 is not installed: pip install -e '.[crosscheck]'") from None
        import cppyy

        cppyy.cppdef(HELPER)
        _NS3 = cppyy.gbl.xc
    return _NS3


#: the PSDU of comm-sinr's 30-byte beacon: an 11-byte ns-3 MAC header and checksum + 19 bytes
PAYLOAD_BYTES = 19
SENSITIVITY_DBM = -100.59  # a noise floor of -101 dBm, cosim's


def speed_run(xs, ys, times, duration_s: float, seed: int) -> dict:
    """One ns-3 run of static nodes at (xs, ys) broadcasting at ``times`` (per node): its wall time
    (building the nodes included, as cosim's run includes its set-up) and its receptions."""
    import cppyy

    xc = ns3_helper()
    vec = cppyy.gbl.std.vector["double"]
    vv = cppyy.gbl.std.vector[vec]()
    for t in times:
        vv.push_back(vec(list(t)))
    t0 = time.perf_counter()
    xc.Run(vec(list(xs)), vec(list(ys)), vv, PAYLOAD_BYTES, SENSITIVITY_DBM, 1, 0.0, 0.0, 0.0, False,
           duration_s + 1.0, duration_s + 0.5, seed)
    wall = time.perf_counter() - t0
    got = len(xc.rx_me)
    return {"wall_s": round(wall, 6), "deliveries": got, "us_per_delivery": round(wall / got * 1e6, 4) if got else None,
            "transmissions": int(sum(len(t) for t in times))}


def comm_sinr_side(n: int, duration_s: float, seed: int) -> dict:
    """ns-3 on the static layout of ``cosim bench``'s comm-sinr workload with n nodes: the same
    positions, Poisson broadcasts at the workload's beacon rate (each node its own stream)."""
    import numpy as np

    from cosim.runs.bench import workload_config

    cfg = workload_config("comm-sinr", n, duration_s, seed)
    pos = np.asarray(cfg.swarm.positions_m, float)
    rate = 1.0 / cfg.beacon.period_s
    rng = np.random.default_rng(np.random.SeedSequence([seed, n, 7]))
    times = []
    for _ in range(n):
        t = np.cumsum(rng.exponential(1.0 / rate, int(duration_s * rate * 1.5) + 20))
        times.append(t[t < duration_s].tolist())
    return {"agents": n, **speed_run(pos[:, 0], pos[:, 1], times, duration_s, seed + 1)}


if __name__ == "__main__":  # one ns-3 measurement as a JSON line (cosim bench --compare-ns3)
    print(json.dumps(comm_sinr_side(int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]))))
