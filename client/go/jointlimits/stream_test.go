package jointlimits_test

import (
	"context"
	"errors"
	"io"
	"math"
	"math/rand"
	"sync"
	"testing"
	"time"

	"google.golang.org/grpc/codes"
	"google.golang.org/protobuf/proto"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

func twoJoints(t testing.TB, name string) *pb.LimitSet {
	t.Helper()
	set, err := jointlimits.ParseLimitSetJSON([]byte(`{"name": "x", "joints": [
		{"joint": "a", "ellipse": {"halfAngleXDeg": 30, "halfAngleYDeg": 50},
		 "twist": {"minDeg": -20, "maxDeg": 20}},
		{"joint": "b", "polygon": {"vertices": [
			{"polarDeg": 40, "azimuthDeg": 0}, {"polarDeg": 60, "azimuthDeg": 90},
			{"polarDeg": 40, "azimuthDeg": 180}, {"polarDeg": 20, "azimuthDeg": 270}]}}]}`))
	if err != nil {
		t.Fatal(err)
	}
	set.Name = name
	return set
}

func randomRotations(n int, seed int64) []float32 {
	rng := rand.New(rand.NewSource(seed))
	out := make([]float32, 4*n)
	for i := 0; i < n; i++ {
		var q [4]float64
		var norm float64
		for k := range q {
			q[k] = rng.NormFloat64()
			norm += q[k] * q[k]
		}
		norm = math.Sqrt(norm)
		for k := range q {
			out[4*i+k] = float32(q[k] / norm)
		}
	}
	return out
}

func putTwo(t testing.TB, c *jointlimits.Client, name string) {
	t.Helper()
	if _, err := c.Put(ctxT(t), twoJoints(t, name), 0); err != nil {
		t.Fatal(err)
	}
}

// Results come back in order, each equal to the unary Evaluate of its batch.
func TestStreamOrderMatchesUnary(t *testing.T) {
	c := dial(t, sharedServer(t))
	putTwo(t, c, "go_stream")
	var batches []*pb.FrameBatch
	for b := 0; b < 90; b++ {
		frames := uint32(1 + (b*7)%23)
		proj := pb.Projection_PROJECTION_RADIAL
		if b%3 == 0 {
			proj = pb.Projection_PROJECTION_NEAREST
		}
		batches = append(batches, jointlimits.NewBatch("go_stream", frames, randomRotations(int(frames)*2, int64(b)),
			jointlimits.EvaluateOptions{Clamp: b%2 == 0, Projection: proj, ReportExcess: b%4 != 1}))
	}
	for _, window := range []int{1, 4, 32} {
		var results []*pb.FrameResult
		err := c.EvaluateStream(ctxT(t), batches, window, func(r *pb.FrameResult) error {
			results = append(results, r)
			return nil
		})
		if err != nil {
			t.Fatalf("window %d: %v", window, err)
		}
		if len(results) != len(batches) {
			t.Fatalf("window %d: %d results for %d batches", window, len(results), len(batches))
		}
		for i, r := range results {
			if r.GetSeq() != batches[i].GetSeq() || jointlimits.BatchError(r) != nil {
				t.Fatalf("result %d: seq %d (want %d), %v", i, r.GetSeq(), batches[i].GetSeq(), jointlimits.BatchError(r))
			}
			u, err := c.Evaluate(ctxT(t), batches[i])
			if err != nil {
				t.Fatal(err)
			}
			u.Seq = r.GetSeq()
			if !proto.Equal(u, r) {
				t.Fatalf("window %d batch %d: stream and unary differ", window, i)
			}
		}
	}
}

// Rejected batches get a result with Error and the stream goes on.
func TestStreamBadBatchesInTheMiddle(t *testing.T) {
	c := dial(t, sharedServer(t))
	putTwo(t, c, "go_stream_bad")
	good := randomRotations(6, 1)
	var batches []*pb.FrameBatch
	for i := 0; i < 30; i++ {
		var b *pb.FrameBatch
		switch i % 10 {
		case 3:
			b = jointlimits.NewBatch("go_no_such_set", 3, good, jointlimits.EvaluateOptions{})
		case 7:
			b = jointlimits.NewBatch("go_stream_bad", 4, good, jointlimits.EvaluateOptions{}) // wrong length
		default:
			b = jointlimits.NewBatch("go_stream_bad", 3, good, jointlimits.EvaluateOptions{ReportExcess: true})
		}
		b.Seq = uint64(1000 + 10*i) // the caller's own seqs are kept
		batches = append(batches, b)
	}
	i := 0
	err := c.EvaluateStream(ctxT(t), batches, 4, func(r *pb.FrameResult) error {
		if r.GetSeq() != uint64(1000+10*i) {
			t.Errorf("result %d has seq %d", i, r.GetSeq())
		}
		berr := jointlimits.BatchError(r)
		switch i % 10 {
		case 3:
			if jointlimits.Code(berr) != codes.NotFound || len(r.GetStatus()) != 0 {
				t.Errorf("batch %d: %v", i, berr)
			}
		case 7:
			if jointlimits.Code(berr) != codes.InvalidArgument {
				t.Errorf("batch %d: %v", i, berr)
			}
		default:
			if berr != nil || len(r.GetStatus()) != 6 || len(r.GetSwingExcessDeg()) != 6 {
				t.Errorf("batch %d: %v, %d status bytes", i, berr, len(r.GetStatus()))
			}
		}
		i++
		return nil
	})
	if err != nil || i != 30 {
		t.Fatalf("EvaluateStream: %v after %d results", err, i)
	}
}

// Everything is sent before anything is read, with batches large enough to
// fill HTTP/2 flow-control windows: the Stream's reader keeps them flowing.
func TestStreamLargeBatchesSentBeforeAnyRecv(t *testing.T) {
	c := dial(t, sharedServer(t))
	putTwo(t, c, "go_stream_large")
	const frames = 40000
	rot := randomRotations(frames*2, 9)
	s, err := c.OpenStream(ctxT(t), 3)
	if err != nil {
		t.Fatal(err)
	}
	const count = 12
	for i := 0; i < count; i++ {
		if _, err := s.Send(jointlimits.NewBatch("go_stream_large", frames, rot,
			jointlimits.EvaluateOptions{Clamp: true, ReportExcess: true})); err != nil {
			t.Fatal(err)
		}
	}
	if s.Pending() != count {
		t.Errorf("Pending = %d", s.Pending())
	}
	if err := s.CloseSend(); err != nil {
		t.Fatal(err)
	}
	for i := 0; i < count; i++ {
		r, err := s.Recv()
		if err != nil {
			t.Fatal(err)
		}
		if r.GetSeq() != uint64(i+1) || len(r.GetRotations()) != frames*2*4 {
			t.Fatalf("result %d: seq %d, %d floats", i, r.GetSeq(), len(r.GetRotations()))
		}
	}
	if _, err := s.Recv(); !errors.Is(err, io.EOF) {
		t.Fatalf("Recv after the last result: %v, want io.EOF", err)
	}
	if err := s.Close(); err != nil {
		t.Fatal(err)
	}
}

func TestStreamSenderAndReceiverGoroutines(t *testing.T) {
	c := dial(t, sharedServer(t))
	putTwo(t, c, "go_stream_conc")
	rot := randomRotations(10, 3)
	s, err := c.OpenStream(ctxT(t), 2)
	if err != nil {
		t.Fatal(err)
	}
	const count = 200
	var wg sync.WaitGroup
	wg.Add(1)
	go func() {
		defer wg.Done()
		for i := 0; ; i++ {
			r, err := s.Recv()
			if jointlimits.Code(err) == codes.FailedPrecondition {
				i--
				time.Sleep(time.Millisecond) // ran ahead of Send
				continue
			}
			if errors.Is(err, io.EOF) {
				if i != count {
					t.Errorf("EOF after %d results", i)
				}
				return
			}
			if err != nil {
				t.Error(err)
				return
			}
			if r.GetSeq() != uint64(i+1) {
				t.Errorf("result %d has seq %d", i, r.GetSeq())
			}
		}
	}()
	for i := 0; i < count; i++ {
		if _, err := s.Send(jointlimits.NewBatch("go_stream_conc", 5, rot, jointlimits.EvaluateOptions{})); err != nil {
			t.Fatal(err)
		}
	}
	if err := s.CloseSend(); err != nil {
		t.Fatal(err)
	}
	wg.Wait()
	if err := s.Close(); err != nil {
		t.Fatal(err)
	}
}

func TestStreamMisuseAndCallbackError(t *testing.T) {
	c := dial(t, sharedServer(t))
	putTwo(t, c, "go_stream_misuse")
	if _, err := c.OpenStream(ctxT(t), 0); jointlimits.Code(err) != codes.InvalidArgument {
		t.Errorf("window 0: %v", err)
	}
	s, err := c.OpenStream(ctxT(t), 2)
	if err != nil {
		t.Fatal(err)
	}
	if _, err := s.Recv(); jointlimits.Code(err) != codes.FailedPrecondition {
		t.Errorf("Recv with nothing sent: %v", err)
	}
	if err := s.CloseSend(); err != nil {
		t.Fatal(err)
	}
	if _, err := s.Send(jointlimits.NewBatch("go_stream_misuse", 1, randomRotations(2, 1), jointlimits.EvaluateOptions{})); jointlimits.Code(err) != codes.FailedPrecondition {
		t.Errorf("Send after CloseSend: %v", err)
	}
	if err := s.Close(); err != nil {
		t.Fatal(err)
	}

	batches := make([]*pb.FrameBatch, 20)
	for i := range batches {
		batches[i] = jointlimits.NewBatch("go_stream_misuse", 1, randomRotations(2, int64(i)), jointlimits.EvaluateOptions{})
	}
	calls := 0
	stop := errors.New("enough")
	err = c.EvaluateStream(ctxT(t), batches, 2, func(*pb.FrameResult) error {
		calls++
		if calls == 5 {
			return stop
		}
		return nil
	})
	if !errors.Is(err, stop) || calls != 5 {
		t.Errorf("EvaluateStream = %v after %d calls", err, calls)
	}
}

func TestStreamContextCancelAndDeadline(t *testing.T) {
	c := dial(t, sharedServer(t))
	putTwo(t, c, "go_stream_ctx")
	ctx, cancel := context.WithCancel(context.Background())
	s, err := c.OpenStream(ctx, 2)
	if err != nil {
		t.Fatal(err)
	}
	if _, err := s.Send(jointlimits.NewBatch("go_stream_ctx", 1, randomRotations(2, 1), jointlimits.EvaluateOptions{})); err != nil {
		t.Fatal(err)
	}
	if _, err := s.Recv(); err != nil {
		t.Fatal(err)
	}
	cancel()
	if err := s.Close(); jointlimits.Code(err) != codes.Canceled {
		t.Errorf("Close after cancel: %v", err)
	}

	dctx, dcancel := context.WithTimeout(context.Background(), time.Millisecond)
	defer dcancel()
	time.Sleep(5 * time.Millisecond)
	if s, err := c.OpenStream(dctx, 2); err == nil {
		_, serr := s.Send(jointlimits.NewBatch("go_stream_ctx", 1, randomRotations(2, 1), jointlimits.EvaluateOptions{}))
		if serr == nil {
			_, serr = s.Recv()
		}
		if jointlimits.Code(serr) != codes.DeadlineExceeded {
			t.Errorf("expired deadline: %v", serr)
		}
		_ = s.Close()
	} else if jointlimits.Code(err) != codes.DeadlineExceeded {
		t.Errorf("OpenStream with an expired deadline: %v", err)
	}
}

// A server that shuts down ends the stream; the Stream reports it instead of
// hanging.
func TestStreamServerShutdown(t *testing.T) {
	srv := startServer(t, false)
	c := dial(t, srv)
	putTwo(t, c, "go_stream_down")
	s, err := c.OpenStream(ctxT(t), 2)
	if err != nil {
		t.Fatal(err)
	}
	rot := randomRotations(2, 1)
	if _, err := s.Send(jointlimits.NewBatch("go_stream_down", 1, rot, jointlimits.EvaluateOptions{})); err != nil {
		t.Fatal(err)
	}
	if _, err := s.Recv(); err != nil {
		t.Fatal(err)
	}
	srv.Stop()
	var failed error
	for i := 0; i < 50 && failed == nil; i++ {
		if _, err := s.Send(jointlimits.NewBatch("go_stream_down", 1, rot, jointlimits.EvaluateOptions{})); err != nil {
			failed = err
			break
		}
		if _, err := s.Recv(); err != nil {
			failed = err
		}
	}
	if failed == nil {
		t.Fatal("the stream outlived its server")
	}
	if err := s.Close(); err == nil {
		t.Error("Close after the server went away: nil error")
	}
}
