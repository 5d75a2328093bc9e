package jointlimits_test

// The conformance vectors (tests/vectors/*.json, format
// `jointlimits-vectors/1`) through the Go client against a real server:
// each vector's limit set is Put, its rotations evaluated with Evaluate and
// again through a Stream (batches of up to 7 frames, a window of 3), and
// every output held to the rules of the core's runner
// (tests/conformance/vector_test.cc) with the vector's tolerances.

import (
	"encoding/json"
	"fmt"
	"math"
	"os"
	"path/filepath"
	"sort"
	"strconv"
	"strings"
	"testing"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

const (
	hemisphereSlack = 1e-6
	nearBoundaryDeg = 1e-3
	maxReported     = 12
)

// number is a float or double field of the protobuf JSON mapping: a JSON
// number or a string ("NaN", "Infinity", "-Infinity", or digits).
type number float64

func (n *number) UnmarshalJSON(b []byte) error {
	var s string
	if err := json.Unmarshal(b, &s); err == nil {
		switch s {
		case "NaN":
			*n = number(math.NaN())
		case "Infinity":
			*n = number(math.Inf(1))
		case "-Infinity":
			*n = number(math.Inf(-1))
		default:
			f, err := strconv.ParseFloat(s, 64)
			if err != nil {
				return err
			}
			*n = number(f)
		}
		return nil
	}
	var f float64
	if err := json.Unmarshal(b, &f); err != nil {
		return err
	}
	*n = number(f)
	return nil
}

// flag is a per-quaternion flag written as 0/1 or false/true.
type flag bool

func (f *flag) UnmarshalJSON(b []byte) error {
	switch strings.TrimSpace(string(b)) {
	case "1", "true":
		*f = true
	case "0", "false":
		*f = false
	default:
		return fmt.Errorf("bad flag %s", b)
	}
	return nil
}

type vectorFile struct {
	Format     string          `json:"format"`
	Name       string          `json:"name"`
	LimitSet   json.RawMessage `json:"limit_set"`
	FrameCount int             `json:"frame_count"`
	JointCount int             `json:"joint_count"`
	Options    struct {
		Clamp        bool   `json:"clamp"`
		Projection   string `json:"projection"`
		ReportExcess bool   `json:"report_excess"`
	} `json:"options"`
	Tolerances struct {
		AngleTolDeg float64 `json:"angle_tol_deg"`
		NormTol     float64 `json:"norm_tol"`
	} `json:"tolerances"`
	Rotations []number `json:"rotations"`
	Expected  struct {
		Status         []int    `json:"status"`
		SwingExcessDeg []number `json:"swing_excess_deg"`
		TwistExcessDeg []number `json:"twist_excess_deg"`
		Rotations      []number `json:"rotations"`
	} `json:"expected"`
	LooseTolDeg  map[string]float64 `json:"loose_tol_deg"`
	NearBoundary []flag             `json:"near_boundary"`
	Near180      []flag             `json:"near_180"`
	NearTie      []flag             `json:"near_tie"`
}

type vector struct {
	vectorFile
	set       *pb.LimitSet
	rotations []float32
	opts      jointlimits.EvaluateOptions
	loose     map[int]float64
}

func (v *vector) tol(i int) float64 {
	if l, ok := v.loose[i]; ok && l > v.Tolerances.AngleTolDeg {
		return l
	}
	return v.Tolerances.AngleTolDeg
}

func loadVector(path string) (*vector, error) {
	data, err := os.ReadFile(path)
	if err != nil {
		return nil, err
	}
	v := &vector{loose: map[int]float64{}}
	if err := json.Unmarshal(data, &v.vectorFile); err != nil {
		return nil, fmt.Errorf("%s: %w", path, err)
	}
	if v.Format != "jointlimits-vectors/1" {
		return nil, fmt.Errorf("%s: unknown format %q", path, v.Format)
	}
	// The limit set goes to the server as written: protobuf JSON.
	if v.set, err = jointlimits.ParseLimitSetJSON(v.LimitSet); err != nil {
		return nil, fmt.Errorf("%s: %w", path, err)
	}
	n := v.FrameCount * v.JointCount
	if len(v.set.GetJoints()) != v.JointCount || len(v.Rotations) != 4*n || len(v.Expected.Status) != n ||
		len(v.NearBoundary) != n || len(v.Near180) != n || len(v.NearTie) != n {
		return nil, fmt.Errorf("%s: array lengths do not match %d frames x %d joints", path, v.FrameCount, v.JointCount)
	}
	for _, x := range v.Rotations {
		v.rotations = append(v.rotations, float32(x))
	}
	proj, ok := pb.Projection_value[v.Options.Projection]
	if !ok {
		return nil, fmt.Errorf("%s: unknown projection %q", path, v.Options.Projection)
	}
	v.opts = jointlimits.EvaluateOptions{Clamp: v.Options.Clamp, ReportExcess: v.Options.ReportExcess,
		Projection: pb.Projection(proj)}
	if v.opts.ReportExcess && (len(v.Expected.SwingExcessDeg) != n || len(v.Expected.TwistExcessDeg) != n) {
		return nil, fmt.Errorf("%s: excess lengths", path)
	}
	if v.opts.Clamp && len(v.Expected.Rotations) != 4*n {
		return nil, fmt.Errorf("%s: clamped length", path)
	}
	for k, tol := range v.LooseTolDeg {
		i, err := strconv.Atoi(k)
		if err != nil {
			return nil, fmt.Errorf("%s: loose_tol_deg key %q", path, k)
		}
		v.loose[i] = tol
	}
	return v, nil
}

func vectorFiles(t *testing.T) []string {
	files, err := filepath.Glob(filepath.Join(sourceDir(), "tests", "vectors", "*.json"))
	if err != nil {
		t.Fatal(err)
	}
	sort.Strings(files)
	return files
}

func norm4(q []float64) float64 { return math.Sqrt(q[0]*q[0] + q[1]*q[1] + q[2]*q[2] + q[3]*q[3]) }

// rotationAngleDeg is the angle of the rotation between a and b (q ~ -q).
func rotationAngleDeg(a, b []float64) float64 {
	na, nb := norm4(a), norm4(b)
	dot := 0.0
	for k := 0; k < 4; k++ {
		dot += a[k] / na * b[k] / nb
	}
	s := 1.0
	if dot < 0 {
		s = -1
	}
	var d2, p2 float64
	for k := 0; k < 4; k++ {
		ua, ub := a[k]/na, s*b[k]/nb
		d2 += (ua - ub) * (ua - ub)
		p2 += (ua + ub) * (ua + ub)
	}
	return 4 * math.Atan2(math.Sqrt(d2), math.Sqrt(p2)) * 180 / math.Pi
}

type failures struct {
	t     *testing.T
	where string
	n     int
	text  strings.Builder
}

func (f *failures) add(i int, format string, args ...any) {
	f.n++
	if f.n <= maxReported {
		fmt.Fprintf(&f.text, "  [%d] %s\n", i, fmt.Sprintf(format, args...))
	}
}

func (f *failures) report() {
	if f.n > 0 {
		f.t.Errorf("%s: %d mismatches\n%s", f.where, f.n, f.text.String())
	}
}

func checkResult(t *testing.T, c *jointlimits.Client, v *vector, r *pb.FrameResult, where string) {
	t.Helper()
	n := v.FrameCount * v.JointCount
	if err := jointlimits.BatchError(r); err != nil {
		t.Fatalf("%s: %v", where, err)
	}
	if len(r.GetStatus()) != n {
		t.Fatalf("%s: %d status bytes, want %d", where, len(r.GetStatus()), n)
	}
	if v.opts.ReportExcess && (len(r.GetSwingExcessDeg()) != n || len(r.GetTwistExcessDeg()) != n) {
		t.Fatalf("%s: excess lengths %d, %d", where, len(r.GetSwingExcessDeg()), len(r.GetTwistExcessDeg()))
	}
	if !v.opts.ReportExcess && len(r.GetSwingExcessDeg()) != 0 {
		t.Errorf("%s: excess reported without report_excess", where)
	}
	if v.opts.Clamp && len(r.GetRotations()) != 4*n {
		t.Fatalf("%s: %d clamped floats, want %d", where, len(r.GetRotations()), 4*n)
	}
	if !v.opts.Clamp && len(r.GetRotations()) != 0 {
		t.Errorf("%s: rotations returned without clamp", where)
	}
	var again *pb.FrameResult
	if v.opts.Clamp {
		var err error
		again, err = c.EvaluateRotations(ctxT(t), v.set.GetName(), uint32(v.FrameCount), r.GetRotations(),
			jointlimits.EvaluateOptions{ReportExcess: true})
		if err != nil {
			t.Fatalf("%s: re-evaluating the clamped outputs: %v", where, err)
		}
	}

	f := &failures{t: t, where: where}
	defer f.report()
	anyNearBoundary := false
	for i := 0; i < n; i++ {
		joint := i % v.JointCount
		want, have := byte(v.Expected.Status[i]), r.GetStatus()[i]
		invalid := want&jointlimits.InvalidInput != 0
		tol := v.tol(i)
		anyNearBoundary = anyNearBoundary || bool(v.NearBoundary[i])
		if have&^15 != 0 {
			f.add(i, "status %d has unknown bits", have)
		}
		if have&12 != want&12 {
			f.add(i, "hygiene bits: status %d, expected %d", have, want)
		}
		if !v.NearBoundary[i] && have&3 != want&3 {
			f.add(i, "verdict: status %d, expected %d", have, want)
		}
		same := have == want

		if v.opts.ReportExcess {
			gs, gt := float64(r.GetSwingExcessDeg()[i]), float64(r.GetTwistExcessDeg()[i])
			switch {
			case math.IsNaN(gs) || math.IsInf(gs, 0) || math.IsNaN(gt) || math.IsInf(gt, 0) || gs < 0 || gt < 0:
				f.add(i, "excess not finite and >= 0: %v, %v", gs, gt)
			case invalid && (gs != 0 || gt != 0):
				f.add(i, "invalid input reports excess %v, %v", gs, gt)
			default:
				if have&jointlimits.SwingOutside == 0 && gs != 0 {
					f.add(i, "swing inside but excess %v", gs)
				}
				if have&jointlimits.TwistOutside == 0 && gt != 0 {
					f.add(i, "twist inside but excess %v", gt)
				}
				if same && !bool(v.Near180[i]) {
					if d := math.Abs(gs - float64(v.Expected.SwingExcessDeg[i])); d > tol {
						f.add(i, "swing excess %v, expected %v (tol %v)", gs, v.Expected.SwingExcessDeg[i], tol)
					}
					if d := math.Abs(gt - float64(v.Expected.TwistExcessDeg[i])); d > tol {
						f.add(i, "twist excess %v, expected %v (tol %v)", gt, v.Expected.TwistExcessDeg[i], tol)
					}
				}
			}
		}

		if v.opts.Clamp {
			q, e, in := make([]float64, 4), make([]float64, 4), make([]float64, 4)
			finite := true
			for k := 0; k < 4; k++ {
				q[k] = float64(r.GetRotations()[4*i+k])
				e[k] = float64(v.Expected.Rotations[4*i+k])
				in[k] = float64(v.rotations[4*i+k])
				finite = finite && !math.IsNaN(q[k]) && !math.IsInf(q[k], 0)
			}
			if !finite {
				f.add(i, "clamped rotation not finite")
				continue
			}
			if math.Abs(norm4(q)-1) > v.Tolerances.NormTol {
				f.add(i, "clamped rotation has norm %v", norm4(q))
			}
			if invalid {
				if a := rotationAngleDeg(q, e); a > tol {
					f.add(i, "invalid input: output is %v deg from the rest pose", a)
				}
				continue
			}
			dot := (q[0]*in[0] + q[1]*in[1] + q[2]*in[2] + q[3]*in[3]) / (norm4(q) * norm4(in))
			if dot < -hemisphereSlack {
				f.add(i, "output not in the input's hemisphere")
			}
			if same && !bool(v.Near180[i]) && !bool(v.NearTie[i]) {
				if a := rotationAngleDeg(q, e); a > tol {
					f.add(i, "clamped rotation is %v deg from the expected (tol %v)", a, tol)
				}
			}
			slack := tol + nearBoundaryDeg
			freeSwing := v.set.GetJoints()[joint].GetSwing() == nil
			if as := float64(again.GetSwingExcessDeg()[i]); as > slack {
				f.add(i, "clamped output is still %v deg outside (swing)", as)
			}
			if at := float64(again.GetTwistExcessDeg()[i]); at > slack && !(bool(v.Near180[i]) && freeSwing) {
				f.add(i, "clamped output is still %v deg outside (twist)", at)
			}
		}
	}

	var fromStatus, expected uint32
	for fr := 0; fr < v.FrameCount; fr++ {
		g, e := false, false
		for j := 0; j < v.JointCount; j++ {
			g = g || r.GetStatus()[fr*v.JointCount+j]&(jointlimits.SwingOutside|jointlimits.TwistOutside) != 0
			e = e || byte(v.Expected.Status[fr*v.JointCount+j])&(jointlimits.SwingOutside|jointlimits.TwistOutside) != 0
		}
		if g {
			fromStatus++
		}
		if e {
			expected++
		}
	}
	if r.GetViolatingFrames() != fromStatus {
		t.Errorf("%s: violating frames %d, status bytes say %d", where, r.GetViolatingFrames(), fromStatus)
	}
	if !anyNearBoundary && r.GetViolatingFrames() != expected {
		t.Errorf("%s: violating frames %d, expected %d", where, r.GetViolatingFrames(), expected)
	}
}

func TestVectors(t *testing.T) {
	files := vectorFiles(t)
	if len(files) < 20 {
		t.Fatalf("only %d vector files in %s/tests/vectors: an empty or misplaced directory must not pass", len(files), sourceDir())
	}
	c := dial(t, sharedServer(t))
	for _, file := range files {
		file := file
		t.Run(strings.TrimSuffix(filepath.Base(file), ".json"), func(t *testing.T) {
			v, err := loadVector(file)
			if err != nil {
				t.Fatal(err)
			}
			stored, err := c.Put(ctxT(t), v.set, 0)
			if err != nil {
				t.Fatal(err)
			}
			defer c.Delete(ctxT(t), v.set.GetName(), 0)

			r, err := c.EvaluateRotations(ctxT(t), v.set.GetName(), uint32(v.FrameCount), v.rotations, v.opts)
			if err != nil {
				t.Fatal(err)
			}
			if r.GetLimitSetVersion() != stored.GetVersion() {
				t.Errorf("evaluated against version %d, stored %d", r.GetLimitSetVersion(), stored.GetVersion())
			}
			checkResult(t, c, v, r, v.Name+" via Evaluate")

			const perBatch = 7
			var batches []*pb.FrameBatch
			floats := 4 * v.JointCount
			for first := 0; first < v.FrameCount; first += perBatch {
				count := min(perBatch, v.FrameCount-first)
				batches = append(batches, jointlimits.NewBatch(v.set.GetName(), uint32(count),
					v.rotations[first*floats:(first+count)*floats], v.opts))
			}
			all := &pb.FrameResult{}
			seq := uint64(1)
			err = c.EvaluateStream(ctxT(t), batches, 3, func(part *pb.FrameResult) error {
				if part.GetSeq() != seq {
					t.Errorf("stream result seq %d, want %d", part.GetSeq(), seq)
				}
				seq++
				if part.GetLimitSetVersion() != stored.GetVersion() {
					t.Errorf("streamed against version %d", part.GetLimitSetVersion())
				}
				if part.GetError() != nil {
					all.Error = part.GetError()
				}
				all.Status = append(all.Status, part.GetStatus()...)
				all.SwingExcessDeg = append(all.SwingExcessDeg, part.GetSwingExcessDeg()...)
				all.TwistExcessDeg = append(all.TwistExcessDeg, part.GetTwistExcessDeg()...)
				all.Rotations = append(all.Rotations, part.GetRotations()...)
				all.ViolatingFrames += part.GetViolatingFrames()
				return nil
			})
			if err != nil {
				t.Fatal(err)
			}
			checkResult(t, c, v, all, v.Name+" via Stream")
		})
	}
}
