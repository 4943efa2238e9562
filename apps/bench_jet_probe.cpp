// scratch probe (not committed)
#include "../tests/jet_accuracy_eval.h"
#include <chrono>
#include <cstdlib>
int main(int argc, char** argv) {
  crest::CurvatureParams cp;
  auto env = [](const char* n, double d) { const char* v = getenv(n); return v ? atof(v) : d; };
  cp.neighborhood = crest::NeighborhoodParams::knn(int(env("K", 20)));
  cp.jet.degree = int(env("DEG", cp.jet.degree));
  cp.jet.robust = crest::RobustLoss(int(env("LOSS", int(cp.jet.robust))));
  cp.jet.adaptive_scale = env("ADAPT", cp.jet.adaptive_scale) != 0;
  cp.jet.min_neighbors = int(env("KMIN", cp.jet.min_neighbors));
  cp.jet.max_neighbors = int(env("KMAX", cp.jet.max_neighbors));
  cp.jet.ici_gamma = env("GAMMA", cp.jet.ici_gamma);
  cp.jet.scale_floor = env("FLOOR", cp.jet.scale_floor);
  cp.threads = int(env("THREADS", 2));
  double noise = env("NOISE", 0), outl = env("OUTL", 0);
  const char* only = getenv("ONLY");
  crest_test::printMetricsHeader();
  for (std::string name : {"ellipsoid", "monge", "sphere", "cylinder", "torus"}) {
    if (only && name.find(only) == std::string::npos) continue;
    auto surf = crest::makeSurface(name);
    crest::SampleParams sp; sp.count = 5000; sp.seed = 7; sp.noise = noise; sp.outlier_fraction = outl;
    auto s = crest::sampleSurface(*surf, sp);
    crest::CurvatureInput in; in.points = &s.points;
    auto t0 = std::chrono::steady_clock::now();
    auto r = crest::computeCurvature(in, cp);
    auto m = crest_test::evaluateField(s, r.field, surf->closed(), 0.15);
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    crest_test::printMetrics(name, m);
    if (getenv("DIAG")) {
      // error by |k_max| bins
      double bins[6]={0.5,1,2,3,5,1e9}; double se[6]={},sk[6]={}; int c[6]={};
      double kk1=0,kk2=0; int nn=0;
      for (int i=0;i<s.size();++i){ if(s.outlier[i]||!(s.boundary_distance[i]>0.15)||!r.field.valid(i)) continue;
        kk1+=s.k_max[i]*s.k_max[i]; kk2+=s.k_min[i]*s.k_min[i]; nn++;
        int b=0; while(std::abs(s.k_max[i])>bins[b]) b++;
        se[b]+=std::pow(r.field.k_max[i]-s.k_max[i],2)+std::pow(r.field.k_min[i]-s.k_min[i],2); sk[b]+=s.k_max[i]*s.k_max[i]+s.k_min[i]*s.k_min[i]; c[b]++; }
      printf("  rms exact k_max %.3f k_min %.3f\n", sqrt(kk1/nn), sqrt(kk2/nn));
      for(int b=0;b<6;b++) if(c[b]) printf("  |kmax|<%.1f: n=%d rms abs err %.4f (share of total sq err %.2f)\n",bins[b],c[b],sqrt(se[b]/c[b]), se[b]);
    }
  }
}
